#!/usr/bin/env bash
# The test command: sets up .venv from requirements.txt, then runs every package's tests and
# tests/. Extra arguments go to pytest (e.g. scripts/test.sh -k lugre).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
source "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
dirs=()
for d in pkg_*/test tests; do [ -d "$d" ] && dirs+=("$d"); done
exec python -m pytest -p no:cacheprovider "${dirs[@]}" "$@"
