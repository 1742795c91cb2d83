#!/usr/bin/env bash
# Metrics table of bags on stdout; figures and report.md in --out DIR (default ./analysis).
# Usage: scripts/analyze.sh [--out DIR] BAG [BAG ...]   (each a bag folder or an .mcap file)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
LAB_SCRIPT="scripts/$(basename "$0")" exec python -m pkg_common.launch pkg_analysis.analyze "$@"
