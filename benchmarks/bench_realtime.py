"""Realtime mode (1 kHz wall clock), 20 s: period statistics, the share of periods late by more
than 0.5 ms (target <= 1 %), and the share of periods whose command answered that period's
state (target >= 99 %), beside the idle machine's floor measured first, before any graph runs.
Measured for plant + controller alone and for the full recorded graph (friction scenario), and
FPT/SVD's settled RMS error in realtime against the same run in lockstep (target <= 2x)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pkg_bringup.experiment import REALTIME_DRAIN_PERIOD, run_experiment


def machine_floor(duration: float) -> float:
    """Share of 1 ms deadlines a bare sleep loop (no ROS, no work) misses by > 0.5 ms: what
    this machine's scheduler allows at best."""
    n = int(duration * 1000)
    start = time.perf_counter_ns()
    late = 0
    for k in range(n):
        deadline = start + (k + 1) * 1_000_000
        remaining = deadline - time.perf_counter_ns()
        if remaining > 0:
            time.sleep(remaining / 1e9)
        late += time.perf_counter_ns() - deadline > 500_000
    return 100.0 * late / n


def parse(log: str) -> tuple[str, float, float]:
    found = re.search(r"done: (.*)", log)
    if found is None:
        raise RuntimeError("the plant did not finish:\n" + log[-2000:])
    summary = found.group(1)
    late = float(re.search(r"late \d+ \(([\d.]+) %\)", summary).group(1))
    fresh = float(re.search(r"answered in their period ([\d.]+) %", summary).group(1))
    return summary, late, fresh


def report(label: str, log: str, floor: float) -> None:
    try:
        summary, late, fresh = parse(log)
    except RuntimeError:
        failure = re.search(r"\[ERROR\].*?plant: (.*)", log)
        print(f"{label}: the run FAILED: {failure.group(1) if failure else log[-500:]}")
        return
    print(f"{label}: {summary}")
    print(f"  late share {late:.2f} % (target <= 1 %: ratio {1 / max(late, 1e-9):.2f}; "
          f"machine floor {floor:.2f} %); answered in period {fresh:.2f} % (target >= 99 %: "
          f"ratio {fresh / 99:.3f})")


def plant_and_controller(law: str, duration: float) -> str:
    """The plant node in realtime with a controller node; law ``echo``: the bare echo of
    ``benchmarks.bare_graph`` (raw bytes, no work), the floor of the round trip."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    command = ["benchmarks.bare_graph", "echo"] if law == "echo" else [
        "pkg_controllers.controller_node", "--ros-args", "-p", f"law:={law}"]
    controller = subprocess.Popen([sys.executable, "-m", *command], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        plant = subprocess.run([sys.executable, "-m", "pkg_plant.plant_node", "--ros-args",
                                "-p", "sync:=realtime", "-p", f"duration:={duration}"],
                               env=env, capture_output=True, text=True, timeout=120)
    finally:
        controller.terminate()
        controller.wait(timeout=30)
    return plant.stdout + plant.stderr


def stale_phase(folder: Path, period_s: float) -> tuple[int, float]:
    """(stale periods, the share of them in the densest fifth of the phase of ``period_s``).

    From the bag alone: state n+1's effort is the drive applied over step n, so step n was
    stale when it differs from the command stamped t_n. Its wall-clock time is the state's
    log_time (the recorder's receive time). A share near 20 % says the stale periods do not
    follow ``period_s``; a recorder whose drains stall the graph puts most of them in a peak."""
    import numpy as np
    from pkg_mcap.reader import read_bag

    bag = read_bag(folder, ["/joint_states", "/joint_commands"])
    states, commands = bag["/joint_states"], bag["/joint_commands"]
    answered = dict(zip(np.asarray(commands.stamp).tolist(), commands.field("effort")))
    effort, stamps = states.field("effort"), np.asarray(states.stamp)
    stale = [i for i in range(len(stamps) - 1)  # a saturated command counts too (rare)
             if (c := answered.get(int(stamps[i]))) is None
             or not np.array_equal(effort[i + 1], c)]
    if not stale:
        return 0, 0.0
    wall = (np.asarray(states.log_time)[stale] - states.log_time[0]) / 1e9
    bins = np.histogram(np.mod(wall, period_s) / period_s, bins=10, range=(0, 1))[0]
    return len(stale), float(np.sort(bins)[-2:].sum() / len(stale))


def settled_rms(folder: Path):
    from pkg_analysis.metrics import summarize
    from pkg_analysis.run_data import run_data
    from pkg_mcap.reader import read_bag

    s = summarize(run_data(read_bag(folder)))
    return [s[f"e_rms_settled.{j}"] for j in ("pendulum_1", "pendulum_2")]


def main(duration: float = 20.0) -> None:
    floor = machine_floor(duration)  # idle: before any graph is started
    print(f"machine floor (idle, before the graphs): a bare 1 kHz sleep loop is late by "
          f"> 0.5 ms in {floor:.2f} % of its periods")
    report("floor of the round trip: plant + a bare echo controller (raw bytes, no work)",
           plant_and_controller("echo", duration), floor)
    for law in ("slotine_li", "fpt_svd"):
        report(f"plant + {law} controller", plant_and_controller(law, duration), floor)
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp) / "run"
            result = run_experiment("friction", law, "realtime", duration, folder,
                                    log=lambda m: None)
            log = (folder / "logs" / "plant.log").read_text()
            if result.code != 0:
                print(f"full graph {law}: run failed ({result.failed})")
                continue
            report(f"full graph with recording, {law}", log, floor)
            for period in (REALTIME_DRAIN_PERIOD, 0.02):
                count, share = stale_phase(folder, period)
                print(f"  {count} stale periods; in the densest fifth of a {period * 1e3:.0f} ms "
                      f"phase: {100 * share:.0f} % (20 % if unrelated; the recorder drains "
                      f"every {REALTIME_DRAIN_PERIOD * 1e3:.0f} ms)")
            realtime = settled_rms(folder)
            lockstep_folder = Path(tmp) / "lockstep"
            run_experiment("friction", law, "lockstep", duration, lockstep_folder,
                           log=lambda m: None, compose=True)
            lockstep = settled_rms(lockstep_folder)
        ratio = max(r / s for r, s in zip(realtime, lockstep))
        print(f"  {law}: settled RMS e1,e2 realtime {realtime[0]:.3g}, {realtime[1]:.3g} rad; "
              f"lockstep {lockstep[0]:.3g}, {lockstep[1]:.3g}; worst ratio {ratio:.2f} "
              f"(target <= 2: ratio {2 / ratio:.2f})")


if __name__ == "__main__":
    main()
