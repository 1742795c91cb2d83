#!/usr/bin/env bash
# One run of the graph, recorded to MCAP, with a metrics summary at the end.
# Usage: scripts/run_experiment.sh --scenario NAME --law LAW [--sync lockstep|realtime]
#                                  [--duration S] [--out DIR] [--domain N]
#                                  [--param NODE:NAME:=VALUE ...]   (e.g. controller:fpt_svd.K:=10.0)
# Scenarios: pkg_bringup/config/*.yaml. Laws: slotine_li, slotine_li_fixed, fpt_svd.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
LAB_SCRIPT="scripts/$(basename "$0")" exec python -m pkg_common.launch pkg_bringup.experiment "$@"
