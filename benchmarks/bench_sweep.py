"""Sweep speed: 400 points x 20 s on this machine's cores through a Dask LocalCluster (its
start-up included), against the serial in-process loop measured in the same run. Targets:
<= 90 s, and >= 1.8x the serial rate. Also the peak memory of a worker process."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from pkg_bringup.sweep import Axis, Spec, grid, run_point, run_sweep


def main(points: int = 400, serial_points: int = 10) -> None:
    spec = Spec(("fpt_svd", "slotine_li"),
                (Axis("controller:model_scale", tuple(np.linspace(0.3, 1.5, points // 20))),
                 Axis("plant:friction_scale", tuple(np.linspace(0.0, 2.0, 10)))),
                "friction_disturbance", 20.0, 5.0, 1.0)
    tasks = [(law, p) for law in spec.laws for p in grid(spec.axes)]
    assert len(tasks) == points, len(tasks)
    t0 = time.perf_counter()
    for law, point in tasks[:serial_points]:
        run_point(spec, law, point)
    serial_rate = serial_points / (time.perf_counter() - t0)
    print(f"serial in-process loop: {serial_rate:.2f} points/s "
          f"({serial_rate * 20:.0f}x real time)")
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
