#!/usr/bin/env bash
# Creates .venv (Python 3.11) when missing, brings it up to date when requirements.txt changes,
# and installs the project's packages in editable mode. Sourced by the other scripts.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PACKAGES=(pkg_plant pkg_controllers pkg_disturbance pkg_mcap)
PY="${PYTHON:-python3.11}"
command -v "$PY" >/dev/null 2>&1 || PY=python3

if [ ! -x "$VENV/bin/python" ]; then
  echo "setup: creating $VENV" >&2
  "$PY" -m venv "$VENV"
fi
want="$(cat "$ROOT/requirements.txt" "${PACKAGES[@]/%//setup.py}" 2>/dev/null | sha256sum | cut -d' ' -f1)"
stamp="$VENV/.project-stamp"
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "setup: installing requirements.txt and the packages into .venv" >&2
  log="$VENV/install.log"
  if ! { "$VENV/bin/python" -m pip install --disable-pip-version-check -r "$ROOT/requirements.txt"
         for pkg in "${PACKAGES[@]}"; do
           (cd "$ROOT" && "$VENV/bin/python" -m pip install --disable-pip-version-check \
             --no-deps --no-build-isolation -e "./$pkg")
         done; } >"$log" 2>&1; then
    grep -v '^WARNING: Location' "$log" | tail -n 30 >&2
    echo "setup: failed; the whole pip log is $log" >&2
    exit 1
  fi
  echo "$want" > "$stamp"
fi
export PATH="$VENV/bin:$PATH"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
