#!/usr/bin/env bash
# Benchmarks (figures and ratios measured in one run; not tests). Run one graph at a time.
# Usage: scripts/bench.sh [core|mcap|graph|realtime|sweep|view|hosts ...]   (default: all but hosts,
# which needs root and ip netns)
set -euo pipefail
if [ "${1:-}" = "-h" ] || [ "${1:-}" = "--help" ]; then
  printf "usage: %s\n\n%s\n" "scripts/bench.sh [core|mcap|graph|realtime|sweep|view|hosts ...]" \
    "Benchmarks: figures and ratios measured in one run (default: all but hosts, which needs root). Run one graph at a time; see docs/benchmarks.md."
  exit 0
fi
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(python -m pkg_common.domains)}"
for name in "${@:-core mcap graph realtime sweep}"; do
  for b in $name; do
    echo "== $b"
    python -m "benchmarks.bench_$b"
  done
done
