"""The README's first tour, run as written: every command of it, in a fresh folder, and the
line the README says to look for (numbers may differ). So the tour cannot go stale."""

import os
import re
import shlex
import signal
import subprocess
from pathlib import Path

from pkg_common.domains import participants
from rostest_util import start_module, wait_until

ROOT = Path(__file__).resolve().parents[1]


def tour() -> list[tuple[list[str], str]]:
    """(the commands, the expected line) of each step of the README's tour."""
    text = (ROOT / "README.md").read_text()
    section = text.split("## A first tour", 1)[1].split("\n## ", 1)[0]
    steps = re.split(r"\n\d+\. ", section)[1:]
    out = []
    for step in steps:
        commands = [c for c in re.findall(r"`([^`]+)`", step.split("→")[0])
                    if c.split()[0] in ("scripts/run_experiment.sh", "scripts/analyze.sh",
                                        "scripts/set_param.sh", "replay_node",
                                        "scripts/sweep.sh")]
        expected = re.search(r"→ `([^`]+)`", step).group(1)
        out.append((commands, expected))
    return out


def pattern(expected: str) -> re.Pattern:
    """The expected line with its numbers free."""
    parts = re.split(r"\d+(?:\.\d+)?", expected)
    return re.compile(r"\d+(?:\.\d+)?".join(re.escape(p) for p in parts))


def run(command: str, cwd: Path, env: dict) -> str:
    words = shlex.split(command)
    if words[0].startswith("scripts/"):
        words = ["bash", str(ROOT / words[0]), *words[1:]]
    proc = subprocess.run(words, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, (command, proc.stdout[-2000:], proc.stderr[-2000:])
    return proc.stdout + proc.stderr


def test_every_step_of_the_readme_tour_prints_what_it_says(tmp_path, ros_domain):
    steps = tour()
    assert len(steps) == 5 and all(commands for commands, _ in steps)
    env = {**os.environ, "PATH": f"{ROOT / '.venv' / 'bin'}:{os.environ['PATH']}"}
    for commands, expected in steps:
        controller = None
        if commands[0].startswith("scripts/set_param.sh"):  # it needs a running controller
            controller = start_module("pkg_controllers.controller_node")
            pid = controller.pid
            wait_until(lambda pid=pid: pid in participants(ros_domain), 20, "the node")
        try:
            output = "".join(run(command, tmp_path, env) for command in commands)
        finally:
            if controller is not None:
                controller.send_signal(signal.SIGINT)
                controller.wait(timeout=20)
        assert pattern(expected).search(output), (commands, expected, output[-1500:])
