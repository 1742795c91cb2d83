#!/usr/bin/env bash
# A recorded run in Foxglove: the live view beside replay_node, looping the bag.
# Usage: scripts/view.sh BAG [--port 8765] [--rate 1.0] [--once]; open ws://127.0.0.1:PORT.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
LAB_SCRIPT="scripts/$(basename "$0")" exec python -m pkg_common.launch pkg_bringup.view "$@"
