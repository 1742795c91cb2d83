#!/usr/bin/env bash
# Set parameters of a running node: scripts/set_param.sh controller law:=fpt_svd
# Uses the caller's ROS_DOMAIN_ID (run_experiment.sh prints the one it chose).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
LAB_SCRIPT="scripts/$(basename "$0")" exec python -m pkg_common.launch pkg_common.param_client "$@"
