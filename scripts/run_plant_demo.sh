#!/usr/bin/env bash
# Plant demo: the pendulum swings freely (no controller) in realtime mode for a few seconds and
# the plant prints its summary. Usage: scripts/run_plant_demo.sh [DURATION_S]
set -euo pipefail
if [ "${1:-}" = "-h" ] || [ "${1:-}" = "--help" ]; then
  printf "usage: %s\n\n%s\n" "scripts/run_plant_demo.sh [DURATION_S]" \
    "The pendulum swings freely (no controller, realtime, friction on) for DURATION_S seconds (default 3) and the plant prints its summary."
  exit 0
fi
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(python -m pkg_common.domains)}"
exec python -m pkg_plant.plant_node --ros-args -p sync:=realtime -p min_subscribers:=0 \
  -p duration:="${1:-3.0}" -p friction:=true
