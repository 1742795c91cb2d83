"""Realtime mode (1 kHz wall clock), 10 s: period statistics, the share of periods late by more
than 0.5 ms (target <= 1 %), and the share of periods whose command answered that period's
state (target >= 99 %). Measured twice in this run: plant + controller alone, and the full
recorded graph."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from pkg_mcap.experiment import run_experiment


def parse(log: str) -> tuple[str, float, float]:
    summary = re.search(r"done: (.*)", log).group(1)
    late = float(re.search(r"late \d+ \(([\d.]+) %\)", summary).group(1))
    fresh = float(re.search(r"answered in their period ([\d.]+) %", summary).group(1))
    return summary, late, fresh


def report(label: str, log: str) -> None:
    summary, late, fresh = parse(log)
    print(f"{label}: {summary}")
    print(f"  late share {late:.2f} % (target <= 1 %: ratio {1 / max(late, 1e-9):.2f}); "
          f"answered in period {fresh:.2f} % (target >= 99 %: ratio {fresh / 99:.3f})")


def plant_and_controller(law: str, duration: float) -> str:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    controller = subprocess.Popen([sys.executable, "-m", "pkg_controllers.controller_node",
                                   "--ros-args", "-p", f"law:={law}"], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        plant = subprocess.run([sys.executable, "-m", "pkg_plant.plant_node", "--ros-args",
                                "-p", "sync:=realtime", "-p", f"duration:={duration}"],
                               env=env, capture_output=True, text=True, timeout=120)
    finally:
        controller.terminate()
        controller.wait(timeout=30)
    return plant.stdout + plant.stderr


def main(duration: float = 10.0) -> None:
    for law in ("slotine_li", "fpt_svd"):
        report(f"plant + {law} controller", plant_and_controller(law, duration))
        with tempfile.TemporaryDirectory() as tmp:
            result = run_experiment("friction", law, "realtime", duration, Path(tmp) / "run",
                                    log=lambda m: None)
            log = (Path(tmp) / "run" / "logs" / "plant.log").read_text()
        if result.code != 0:
            print(f"full graph {law}: run failed ({result.failed})")
            continue
        report(f"full graph with recording, {law}", log)


if __name__ == "__main__":
    main()
