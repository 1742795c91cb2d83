"""Sweep speed: 400 points x 20 s on this machine's cores through a Dask LocalCluster (its
start-up included), against the serial in-process loop measured in the same run. Targets:
<= 15 s with the compiled loop (issue 27; 90 s before it), and >= 1.8x the serial rate.
``--map``: a 10,000-point map of 20 s runs (target <= 5 min, memory flat: the process tree's
RSS at each quarter of the run).

Memory (target: a 10,000-point sweep fits in 1 GiB): the peak resident memory of the whole
process tree (this process with the client and scheduler, nannies, workers), sampled every
0.1 s, during the 400-point sweep of 20 s points (what one point's trajectory costs a worker)
and during a 10,000-point sweep of 0.05 s points (what the number of points costs: futures,
rows, points.jsonl; a worker keeps no trajectory between points). ``--no-memory`` skips the
second. Then (``--no-huge`` skips it) a 10^6-point sweep of 0.05 s runs against a 10^4-point
one, each run until its first progress line and 20 s more: the time to that line and the
peak RSS (the grid and the tasks are generated as they are submitted, so neither grows with
the grid)."""

from __future__ import annotations

import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
from pkg_bringup.sweep import Axis, Spec, grid, run_point, run_sweep
from pkg_controllers.compiled_loop import LoopBuffers


def _points(tasks):
    """Several (spec, law, point) in one process, the loop's arrays reused as run_batch does."""
    buffers = LoopBuffers()
    return [run_point(*task, None, buffers) for task in tasks]


class PeakMemory:
    """Peak summed RSS of this process and all its descendants, sampled in a thread."""

    def __init__(self, period: float = 0.1):
        import psutil

        self.me, self.period, self.peak = psutil.Process(), period, 0
        self.samples: list[tuple[float, int]] = []  # (time [s], summed RSS [B])
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        import psutil

        while not self._stop.is_set():
            total = 0
            for proc in [self.me, *self.me.children(recursive=True)]:
                try:
                    total += proc.memory_info().rss
                except psutil.Error:
                    pass  # ended between listing and reading
            self.peak = max(self.peak, total)
            self.samples.append((time.perf_counter(), total))
            self._stop.wait(self.period)

    def quarters(self) -> list[int]:
        """The RSS at 25, 50, 75 and 100 % of the sampled time [MiB]."""
        if not self.samples:
            return []
        start, end = self.samples[0][0], self.samples[-1][0]
        marks = [start + f * (end - start) for f in (0.25, 0.5, 0.75, 1.0)]
        return [next(rss for t, rss in self.samples if t >= mark) // 2**20 for mark in marks]

    def __enter__(self) -> PeakMemory:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()


def _square_map(count: int, duration: float, low_scale: float, settle: float, period: float):
    """Two laws x model scale x friction scale, ~``count`` points, swept: (points, wall [s],
    its PeakMemory)."""
    side = int(round((count / 2) ** 0.5))
    spec = Spec(("fpt_svd", "slotine_li"),
                (Axis("controller:model_scale", tuple(np.linspace(low_scale, 1.5, side))),
                 Axis("plant:friction_scale", tuple(np.linspace(0.0, 2.0, side)))),
                "friction_disturbance", duration, settle, 1.0)
    with tempfile.TemporaryDirectory() as tmp, PeakMemory(period) as peak:
        t0 = time.perf_counter()
        run_sweep(spec, Path(tmp) / "sw", log=lambda m: None)
        wall = time.perf_counter() - t0
    return 2 * side * side, wall, peak


def memory_of_many_points(count: int = 10_000) -> None:
    total, wall, peak = _square_map(count, 0.05, 0.5, 0.0, 0.1)
    print(f"memory: {total:,} points (0.05 s each) in {wall:.0f} s, peak RSS of the whole "
          f"process tree {peak.peak / 2**20:,.0f} MiB (ratio to 1 GiB: "
          f"{2**30 / peak.peak:.2f})")


def map_of_many_points(count: int = 10_000, duration: float = 20.0) -> None:
    """A map out of reach before the compiled loop."""
    total, wall, peak = _square_map(count, duration, 0.3, 5.0, 1.0)
    print(f"map: {total:,} points x {duration:g} s in {wall:.0f} s, start-up included (ratio to "
          f"5 min: {300 / wall:.2f}); RSS of the process tree at each quarter of the run "
          f"{peak.quarters()} MiB, peak {peak.peak / 2**20:,.0f} MiB")


def overhead_of_a_point(spec: Spec, sample: list) -> tuple[float, float]:
    """([s] the compiled loop alone, [s] the whole run_point as a batch runs it) per point of
    ``sample``, medians of each point's best of 3: what metrics, rows and set-up add to a
    point's loop, with the loop's arrays new for every point and reused (LoopBuffers, as
    run_batch does); and, for Slotine-Li, the C twin's time for the same steps
    (benchmarks/c_twin), the machine's limit."""
    import statistics
    import subprocess

    from pkg_bringup.sweep import point_values
    from pkg_controllers.compiled_loop import run_compiled

    from benchmarks import c_twin
    from benchmarks.bench_core import best_of

    loops, fresh, reused, twin_s = [], [], [], []
    folder = Path(tempfile.mkdtemp(prefix="c_twin-"))
    twin = c_twin.build(folder)
    buffers = LoopBuffers()
    for law, point in sample:
        values = point_values(spec, law, point)  # resolved by the client, as a sweep does
        inputs = c_twin.loop_inputs(spec.scenario, law, spec.duration, point)
        loops.append(best_of(lambda inputs=inputs: run_compiled(*inputs, buffers), 3))
        fresh.append(best_of(lambda law=law, point=point, values=values:
                             run_point(spec, law, point, values), 3))
        reused.append(best_of(lambda law=law, point=point, values=values:
                              run_point(spec, law, point, values, buffers), 3))
        if twin is not None and law == "slotine_li":
            c_twin.write_inputs(folder / "in.txt", inputs)
            done = subprocess.run([str(twin), str(folder / "in.txt"), "-", "3"], check=True,
                                  capture_output=True, text=True)
            twin_s.append(float(done.stdout) * inputs[-1])
    loop, new, whole = (statistics.median(x) for x in (loops, fresh, reused))
    print(f"a point in-process ({spec.duration:g} s, medians of {len(sample)}): its compiled "
          f"loop {loop:.4f} s; run_point with new arrays {new:.4f} s (metrics, rows, set-up "
          f"and fresh memory {(new - loop) / loop:.0%} of the loop's time), with its arrays "
          f"reused as a batch runs it {whole:.4f} s ({(whole - loop) / loop:.0%})")
    if twin_s:
        limit = statistics.median(twin_s)
        print(f"the C twin's time for a Slotine-Li point's steps: {limit:.4f} s "
              f"({1 / limit:.1f} points/s a worker at the machine's limit)")
    return loop, whole


def main(points: int = 400, serial_points: int = 30) -> None:
    spec = Spec(("fpt_svd", "slotine_li"),
                (Axis("controller:model_scale", tuple(np.linspace(0.3, 1.5, points // 20))),
                 Axis("plant:friction_scale", tuple(np.linspace(0.0, 2.0, 10)))),
                "friction_disturbance", 20.0, 5.0, 1.0)
    tasks = [(law, p) for law in spec.laws for p in grid(spec.axes)]
    assert len(tasks) == points, len(tasks)
    # a seeded random sample, as many points of each law: a stride through the grid picks one
    # friction value only (a stride of 20 over the 10 friction values took frictionless
    # points only, the cheapest, and made Dask look slower than it is)
    rng, per_law = np.random.default_rng(0), len(tasks) // len(spec.laws)
    sample = [tasks[k * per_law + int(i)] for k in range(len(spec.laws))
              for i in sorted(rng.choice(per_law, serial_points // len(spec.laws),
                                         replace=False))]
    buffers = LoopBuffers()
    for law in spec.laws:  # each law's loop loaded from numba's cache before it is timed
        run_point(spec, law, sample[0][1], None, buffers)
    t0 = time.perf_counter()
    for law, point in sample:
        run_point(spec, law, point, None, buffers)
    serial_rate = len(sample) / (time.perf_counter() - t0)
    print(f"serial in-process loop: {serial_rate:.2f} points/s "
          f"({serial_rate * 20:.0f}x real time)")
    loop_s, point_s = overhead_of_a_point(spec, sample)
    # the machine's own parallel limit: the same sample on every core, plain processes, no Dask
    from concurrent.futures import ProcessPoolExecutor

    cores = os.cpu_count() or 1
    t0 = time.perf_counter()
    with ProcessPoolExecutor(cores) as pool:
        list(pool.map(_points, [[(spec, law, point) for law, point in sample]] * cores))
    parallel_rate = len(sample) * cores / (time.perf_counter() - t0)
    print(f"plain process pool on {cores} cores (no Dask): {parallel_rate:.2f} points/s = "
          f"{parallel_rate / serial_rate:.2f}x the serial loop: this machine's parallel limit")
    with tempfile.TemporaryDirectory() as tmp, PeakMemory() as peak:
        t0 = time.perf_counter()
        run_sweep(spec, Path(tmp) / "sw", log=lambda m: None)
        wall = time.perf_counter() - t0
    rate = points / wall
    print(f"dask LocalCluster: {points} points x 20 s in {wall:.1f} s, start-up included "
          f"(ratio to 15 s: {15 / wall:.2f}); {rate:.2f} points/s = {rate / serial_rate:.2f}x "
          f"the serial loop (target >= 1.8: ratio {rate / serial_rate / 1.8:.2f}); peak RSS "
          f"of the process tree {peak.peak / 2**20:,.0f} MiB")
    workers = cores
    share = (workers / rate - loop_s) / loop_s
    print(f"a point's overhead in the sweep: {workers / rate:.3f} s of a worker a point, against "
          f"{point_s:.3f} s for run_point in-process and {loop_s:.3f} s for its compiled loop "
          f"alone: Dask, the cluster's start-up and the rest {share:.0%} of the loop's time")
    if "--no-memory" not in sys.argv:
        memory_of_many_points()
    if "--map" in sys.argv:
        map_of_many_points()
    if "--no-huge" not in sys.argv:
        huge_sweeps()


def first_line_of(points: int, folder: Path, run_on: float = 20.0) -> tuple[float, float]:
    """(seconds to the first progress line, peak RSS of the process tree [MiB]) of
    scripts/sweep.sh over ``points`` points of 0.05 s runs, stopped ``run_on`` s later."""
    import signal
    import subprocess

    side = round(points ** 0.5)
    args = [sys.executable, "-m", "pkg_bringup.sweep", "--laws", "slotine_li", "--vary",
            f"controller:model_scale=0.3:1.5:{side}", "--vary",
            f"plant:friction_scale=0:2:{points // side}", "--scenario", "friction",
            "--duration", "0.05", "--settle", "0.0", "--out", str(folder)]
    with PeakMemory() as peak:
        t0 = time.perf_counter()
        proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                text=True)
        first = None
        for line in proc.stdout:
            if line.startswith("["):
                first = time.perf_counter() - t0
                break
        deadline = time.perf_counter() + run_on
        while time.perf_counter() < deadline and proc.poll() is None:
            proc.stdout.readline()
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=120)
    return first, peak.peak / 2**20


def huge_sweeps() -> None:
    found = {}
    with tempfile.TemporaryDirectory() as tmp:
        for points in (10_000, 1_000_000):
            found[points] = first_line_of(points, Path(tmp) / str(points))
            print(f"{points:,}-point sweep of 0.05 s runs: first progress line after "
                  f"{found[points][0]:.1f} s, peak RSS of the process tree "
                  f"{found[points][1]:,.0f} MiB (to 20 s after that line)")
    (t_small, m_small), (t_large, m_large) = found[10_000], found[1_000_000]
    print(f"10^6 against 10^4 points: first line x{t_large / t_small:.2f}, peak RSS "
          f"x{m_large / m_small:.2f} (100x the points)")


if __name__ == "__main__":
    main()
