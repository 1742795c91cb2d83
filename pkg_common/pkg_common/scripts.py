"""What the shell scripts tell the Python programs they start. No rclpy."""

from __future__ import annotations

import os


def script_name() -> str | None:
    """The script a program was started from (``scripts/run_experiment.sh``), so that its
    ``--help`` and usage lines name what the user typed; None when started directly. Taken out
    of the environment, so that the nodes a program starts do not inherit it."""
    return os.environ.pop("LAB_SCRIPT", None)
