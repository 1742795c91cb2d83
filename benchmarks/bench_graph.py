"""Lockstep speed of the graph, beside the limits of its own message pattern measured in the
same run (benchmarks.bare_graph: the same seven topics and handshake, raw bytes, no work):

- the bare graph as four processes and composed in one, steps/s, each measured right before
  the full graph it is compared with (three pairs a mode; medians);
- the full graph with recording (friction_disturbance, fpt_svd, 20 s), separate processes and
  composed: the plant's own x real time, and the ratios to 2x / 5x real time and to the limits;
- run_experiment.sh end to end (start-up, run, shutdown, metrics), and the start-up alone: from
  launching the script to the plant's first step; then the start-up with the nodes' kernels
  built ahead of time against numba's cached JIT (interleaved pairs);
- every run's bag holds every message (a fast run that lost some is an error, not a figure).

Targets (the speed issue): separate >= 2x real time and >= 0.8 of its limit; composed >= 5x
and >= 0.5 of its limit; a 20 s run_experiment.sh >= 1.6x (composed >= 3x); start-up <= 2 s.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pkg_common.domains import private_domain
from pkg_common.names import GRAPH_TOPICS
from pkg_mcap.reader import read_bag

ROOT = Path(__file__).resolve().parents[1]


def env() -> dict:
    return {**os.environ, "ROS_DOMAIN_ID": str(private_domain()),
            "PYTHONUNBUFFERED": "1"}


def bare(composed: bool, steps: int = 5000) -> float:
    """The limit, set up as run_experiment sets up the graph: the default scheduling, a
    recorder of its own under SCHED_BATCH, the disturbance a step ahead."""
    e = env()
    cmd = [sys.executable, "-m", "benchmarks.bare_graph"]
    if composed:
        out = subprocess.run([*cmd, "plant", "controller", "disturbance", "recorder",
                              "--steps", str(steps)], capture_output=True, text=True,
                             env=e, timeout=300).stdout
    else:
        peers = [subprocess.Popen([*cmd, role],
                                  env=e, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                 for role in ("controller", "disturbance", "recorder")]
        try:
            out = subprocess.run([*cmd, "plant", "--steps", str(steps)],
                                 capture_output=True, text=True, env=e, timeout=300).stdout
        finally:
            for p in peers:
                p.terminate()
                p.wait(timeout=30)
    return float(re.search(r"steps/s (\d+)", out).group(1))


def experiment(compose: bool, duration: float = 20.0,
               extra_env: dict | None = None) -> tuple[float, float, float]:
    """(plant's x real time, the whole command's x real time, start-up s)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        args = ["bash", str(ROOT / "scripts" / "run_experiment.sh"), "--scenario",
                "friction_disturbance", "--law", "fpt_svd", "--duration", str(duration),
                "--out", str(out)] + (["--compose"] if compose else [])
        launched = time.time()
        proc = subprocess.run(args, capture_output=True, text=True,
                              env={**env(), **(extra_env or {})}, timeout=600)
        wall = time.time() - launched
        if proc.returncode != 0:
            raise RuntimeError(proc.stderr[-2000:])
        log = (out / "logs" / ("graph.log" if compose else "plant.log")).read_text()
        counts = read_bag(out).counts()
    states = round(duration * 1000)
    # a fast run that drops messages is no run (the 1 kHz topics; /parameter_events and the
    # live changes carry what happened, not one message a step)
    missing = {t: states - counts.get(t, 0) for t in GRAPH_TOPICS if counts.get(t, 0) < states}
    if missing:
        raise RuntimeError(f"the recorder lost messages: {missing}")
    speed = float(re.search(r"\(([\d.]+)x real time\)", log).group(1))
    first = float(re.search(r"\[INFO\] \[([\d.]+)\] \[plant\]: plant: peers present", log)
                  .group(1))
    return speed, duration / wall, first - launched


def median(values):
    ordered = sorted(values)
    return ordered[len(ordered) // 2]


def main(reps: int = 3) -> None:
    """Each mode as ``reps`` pairs of (its limit, the full graph) back to back: the machine's
    speed drifts by +-30 % within minutes, so each ratio is taken within its pair, and the
    figures are medians over the pairs."""
    for compose in (False, True):
        label = "composed" if compose else "separate"
        target, share, run_target = (5.0, 0.5, 3.0) if compose else (2.0, 0.8, 1.6)
        rows = []
        for rep in range(reps):
            limit = bare(compose) / 1000
            speed, whole, startup = experiment(compose)
            rows.append((limit, speed, speed / limit, whole, startup))
            print(f"{label} pair {rep + 1}/{reps}: limit {limit:.2f}x real time (bare graph, "
                  f"7 topics, raw bytes, no work), full graph with recording {speed:.2f}x = "
                  f"{speed / limit:.2f} of it; run_experiment.sh 20 s end to end {whole:.2f}x"
                  f", start-up {startup:.2f} s", flush=True)
        limit, speed, ratio, whole, startup = (median(column) for column in zip(*rows))
        print(f"{label}: medians of {reps}: full graph {speed:.2f}x real time (ratio to "
              f"{target:g}x: {speed / target:.2f}); to its limit ({limit:.2f}x): {ratio:.2f}, "
              f"target {share}; run_experiment.sh {whole:.2f}x (ratio to {run_target}x: "
              f"{whole / run_target:.2f}); start-up {startup:.2f} s (ratio to 2 s: "
              f"{2 / startup:.2f})", flush=True)


def startup_pairs(reps: int = 3) -> None:
    """Start-up with the nodes' kernels built ahead of time (pkg_common.aot) against numba's
    cached JIT (LAB_NO_AOT=1), interleaved pairs of 2 s runs, medians."""
    times = {"ahead of time": [], "numba JIT": []}
    for rep in range(reps):
        order = list(times) if rep % 2 == 0 else list(times)[::-1]
        for mode in order:
            extra = {"LAB_NO_AOT": "1"} if mode == "numba JIT" else {}
            times[mode].append(experiment(False, 2.0, extra)[2])
        print(f"start-up pair {rep + 1}/{reps}: " + ", ".join(
            f"{mode} {values[-1]:.2f} s" for mode, values in times.items()), flush=True)
    ahead, jit = median(times["ahead of time"]), median(times["numba JIT"])
    print(f"start-up: medians of {reps}: kernels built ahead of time {ahead:.2f} s, numba's "
          f"cached JIT {jit:.2f} s (ratio {jit / ahead:.2f}); ratio to 2 s: {2 / ahead:.2f}",
          flush=True)


if __name__ == "__main__":
    main()
    startup_pairs()
