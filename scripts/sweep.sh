#!/usr/bin/env bash
# Robustness maps: grids of in-process closed loops as Dask tasks (LocalCluster by default,
# --scheduler tcp://HOST:PORT for an existing cluster). See python -m pkg_bringup.sweep -h.
# Usage: scripts/sweep.sh --laws slotine_li,fpt_svd --vary NODE:PARAM=START:STOP:COUNT
#        [--vary ...] [--scenario NAME] [--duration S] [--settle S] [--scheduler ADDRESS]
#        [--workers N] [--out DIR]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
LAB_SCRIPT="scripts/$(basename "$0")" exec python -m pkg_common.launch pkg_bringup.sweep "$@"
