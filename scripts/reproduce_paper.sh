#!/usr/bin/env bash
# The main job: the paper's five scenarios and two with friction that sticks (stick_slip,
# regulation), each with slotine_li, slotine_li_fixed, fpt_svd and fpt_svd_unbounded, through
# the ROS 2 graph, recorded to MCAP, analysed into DIR/report.md.
# Usage: scripts/reproduce_paper.sh [--out DIR] [--duration S] [--force] (--help for all)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
for arg in "$@"; do  # --help: no set-up, no build
  if [ "$arg" = "-h" ] || [ "$arg" = "--help" ]; then
    source "$ROOT/scripts/setup_env.sh"
    LAB_SCRIPT="scripts/$(basename "$0")" exec python -m pkg_common.launch pkg_bringup.study "$@"
  fi
done
source "$ROOT/scripts/setup_env.sh"
# The nodes' kernels built ahead of time once (1 s when current): without them every node of
# the 28 runs calls numba's dispatcher, and a run takes twice as long.
python -m pkg_common.launch pkg_bringup.warm --nodes >&2
LAB_SCRIPT="scripts/$(basename "$0")" exec python -m pkg_common.launch pkg_bringup.study "$@"
