#!/usr/bin/env bash
# The test command: sets up .venv from requirements.txt, installs Foxglove's parsers from npm
# (pinned in tests/foxglove/package-lock.json) as an independent bag reader, then runs every
# package's tests and tests/. Extra arguments go to pytest (e.g. scripts/test.sh -k lugre).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
fox="$ROOT/tests/foxglove"
if [ ! -f "$fox/node_modules/.package-lock.json" ] || \
   ! cmp -s "$fox/package-lock.json" "$fox/node_modules/.lab-lock"; then
  if command -v npm >/dev/null 2>&1; then
    echo "setup: installing Foxglove's parsers (npm ci in tests/foxglove)" >&2
    (cd "$fox" && npm ci --silent --no-audit --no-fund >&2) && \
      cp "$fox/package-lock.json" "$fox/node_modules/.lab-lock"
  else
    echo "setup: npm not found; the Foxglove reader test will fail" >&2
  fi
fi
dirs=()
for d in pkg_*/test tests; do [ -d "$d" ] && dirs+=("$d"); done
exec python -m pytest -p no:cacheprovider "${dirs[@]}" "$@"
