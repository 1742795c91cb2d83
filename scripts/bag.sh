#!/usr/bin/env bash
# Bag tools: info (like ros2 bag info), reindex (like ros2 bag reindex, for a killed
# recording), export --csv DIR [--topics ...] (one CSV per topic).
# Usage: scripts/bag.sh info BAG | reindex BAG | export BAG --csv DIR [--topics T ...]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
LAB_SCRIPT="scripts/$(basename "$0")" exec python -m pkg_common.launch pkg_mcap.bag_tools "$@"
