#!/usr/bin/env bash
# The main job: every scenario of the paper with slotine_li, slotine_li_fixed and fpt_svd,
# through the ROS 2 graph, recorded to MCAP, analysed into DIR/report.md.
# Usage: scripts/reproduce_paper.sh [--out DIR] [--duration S] [--force]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
LAB_SCRIPT="scripts/$(basename "$0")" exec python -m pkg_common.launch pkg_bringup.study "$@"
