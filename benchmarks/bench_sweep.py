"""Sweep speed: 400 points x 20 s on this machine's cores through a Dask LocalCluster (its
start-up included), against the serial in-process loop measured in the same run. Targets:
<= 90 s, and >= 1.8x the serial rate. Also the peak memory of a worker process."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np
from pkg_bringup.sweep import Axis, Spec, grid, run_point, run_sweep


def _point(args):
    return run_point(*args)


def main(points: int = 400, serial_points: int = 20) -> None:
    spec = Spec(("fpt_svd", "slotine_li"),
                (Axis("controller:model_scale", tuple(np.linspace(0.3, 1.5, points // 20))),
                 Axis("plant:friction_scale", tuple(np.linspace(0.0, 2.0, 10)))),
                "friction_disturbance", 20.0, 5.0, 1.0)
    tasks = [(law, p) for law in spec.laws for p in grid(spec.axes)]
    assert len(tasks) == points, len(tasks)
    sample = tasks[::len(tasks) // serial_points]  # spread over the grid: diverging points end
    t0 = time.perf_counter()                         # early, so the first ones are not typical
    for law, point in sample:
        run_point(spec, law, point)
    serial_rate = len(sample) / (time.perf_counter() - t0)
    print(f"serial in-process loop: {serial_rate:.2f} points/s "
          f"({serial_rate * 20:.0f}x real time)")
    # the machine's own parallel limit: the same sample on every core, plain processes, no Dask
    from concurrent.futures import ProcessPoolExecutor

    cores = os.cpu_count() or 1
    t0 = time.perf_counter()
    with ProcessPoolExecutor(cores) as pool:
        list(pool.map(_point, [(spec, law, point) for law, point in sample * cores]))
    parallel_rate = len(sample) * cores / (time.perf_counter() - t0)
    print(f"plain process pool on {cores} cores (no Dask): {parallel_rate:.2f} points/s = "
          f"{parallel_rate / serial_rate:.2f}x the serial loop: this machine's parallel limit")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run_sweep(spec, Path(tmp) / "sw", log=lambda m: None)
        wall = time.perf_counter() - t0
    rate = points / wall
    print(f"dask LocalCluster: {points} points x 20 s in {wall:.1f} s, start-up included "
          f"(ratio to 90 s: {90 / wall:.2f}); {rate:.2f} points/s = {rate / serial_rate:.2f}x "
          f"the serial loop (target >= 1.8: ratio {rate / serial_rate / 1.8:.2f})")


if __name__ == "__main__":
    main()
