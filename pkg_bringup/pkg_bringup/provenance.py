"""Where a run came from, written into its bag (metadata.yaml's ``custom_data`` and the MCAP
metadata record ``adaptive_control_lab.provenance``), read back from a bag, and turned into
the run again (``run_experiment.sh --from-bag``). No rclpy.

Keys (all strings, as rosbag2's custom_data holds them): ``scenario``, ``law``, ``sync``,
``duration``, ``parameters.<node>`` (JSON: every parameter value the node was given, after the
scenario file and the overrides), ``lab_version`` (git commit, ``+dirty`` when the checkout
had changes), ``machine`` (JSON: cores, Python, platform), ``ros_distro``, ``started`` (UTC,
ISO 8601), ``command``.
"""

from __future__ import annotations

import json
import os
import platform
import shlex
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

from .checks import ExperimentError

ROOT = Path(__file__).resolve().parents[2]
RUN_NODES = ("plant", "controller", "disturbance")
NOT_REPEATED = {"status_file", "sync", "duration", "law"}  # the run's own, set again by it


def lab_version(root: Path = ROOT) -> str:
    """The checkout's commit (``+dirty`` with uncommitted changes), or 'unknown'."""
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"],
                                capture_output=True, text=True, timeout=10)
        if commit.returncode != 0:
            return "unknown (not a git checkout)"
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10).stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        return "unknown (no git)"
    return commit.stdout.strip() + ("+dirty" if dirty else "")


def machine() -> dict:
    return {"cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform(), "hostname": platform.node()}


def provenance(scenario: str, law: str, sync: str, duration: float, values: dict,
               **run) -> dict:
    """The custom_data of a run; ``run``: anything else the run was given (compose, hosts,
    view), kept as text."""
    from pkg_mcap.bag_writer import ROS_DISTRO

    data = {"scenario": scenario, "law": law, "sync": sync, "duration": repr(float(duration)),
            **{f"parameters.{node}": json.dumps(values[node], sort_keys=True)
               for node in RUN_NODES if node in values},
            "lab_version": lab_version(), "machine": json.dumps(machine()),
            "ros_distro": ROS_DISTRO,
            "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "command": shlex.join(["scripts/run_experiment.sh", *sys.argv[1:]])}
    data |= {k: str(v) for k, v in run.items() if v not in (None, False)}
    return data


def read(bag: Path) -> dict:
    """A bag's provenance ({} when it has none): :func:`pkg_mcap.bag_files.custom_data`."""
    from pkg_mcap.bag_files import custom_data

    return custom_data(bag)


def _text(value) -> str:
    """A parameter value as `-p NAME:=VALUE` takes it (rcl's YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_text(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def repeat(bag: Path):
    """(scenario, law, sync, duration, overrides) that run ``bag``'s run again: the
    parameters the nodes were given that differ from the scenario file's and the defaults
    today (so a scenario file changed since still gives the recorded run)."""
    from .checks import node_values

    data = read(bag)
    missing = [k for k in ("scenario", "law", "sync", "duration") if k not in data]
    if missing:
        raise ExperimentError("experiment", f"--from-bag {bag}: the bag does not say how it was "
                              f"made (no {', '.join(missing)} in its custom_data); it was "
                              "recorded by another tool or an older lab")
    scenario, law, sync = data["scenario"], data["law"], data["sync"]
    duration = float(data["duration"])
    now = node_values(scenario, law, sync, duration, {})
    extra = {}
    for node in RUN_NODES:
        recorded = json.loads(data.get(f"parameters.{node}", "{}"))
        for name, value in recorded.items():
            if name not in NOT_REPEATED and now[node].get(name) != value:
                extra.setdefault(node, {})[name] = _text(value)
    return scenario, law, sync, duration, extra
