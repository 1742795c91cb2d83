"""``python -m pkg_common.launch MODULE [ARG ...]`` runs a lab program as ``python -m MODULE``
would (the scripts/ start every program so), and ends an interrupt the program does not
handle itself (Ctrl-C during its imports, or in a phase without a handler of its own) in one
line and exit 130, never a traceback; SIGTERM and SIGHUP likewise (143, 129), by SystemExit, so
that every ``finally`` of the program still runs (its children stopped, its files closed). A
program that handles them itself (run_experiment while its graph runs) replaces these handlers
for that time. No rclpy.
"""

from __future__ import annotations

import os
import runpy
import signal
import sys


def main() -> None:
    if len(sys.argv) < 2:
        print("usage: python -m pkg_common.launch MODULE [ARG ...]", file=sys.stderr)
        raise SystemExit(2)
    module = sys.argv[1]
    sys.argv = [module, *sys.argv[2:]]
    name = os.environ.get("LAB_SCRIPT") or module

    def stop(signum, frame):
        print(f"{name}: stopped by {signal.Signals(signum).name}", file=sys.stderr)
        raise SystemExit(128 + signum)

    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, stop)
    try:
        runpy.run_module(module, run_name="__main__", alter_sys=True)
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        raise SystemExit(130) from None


if __name__ == "__main__":
    main()
