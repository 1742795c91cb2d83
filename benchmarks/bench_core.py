"""The numeric core's speed: the plant stepper and each law's update as the nodes call them,
and the in-process loop, compiled (pkg_common.jit) and, in a child process of the same run, the
same source uncompiled (NUMBA_DISABLE_JIT=1).

Prints figures and their ratios to the targets, measured in this one run:
stepper >= 50,000 steps/s; law update <= 50 µs; the compiled in-process loop (20 s,
friction) >= 500x real time for Slotine-Li and FPT/SVD and >= 10x the uncompiled source.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

from pkg_controllers.closed_loop import run_closed_loop
from pkg_controllers.laws import LAWS, ControllerConfig, make_law
from pkg_plant.params import ROUGH_MODEL, PlantConfig
from pkg_plant.stepper import ZERO3, PlantState, PlantStepper


def best_of(fn, repeats=5):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    stepper = PlantStepper(PlantConfig(friction_enabled=True))
    n = 20000

    def steps():
        s = PlantState.make((0.6, -0.4, 0.0), (0.1, 0.2, 0.3))
        for _ in range(n):
            s = stepper.step(s, (1.0, 2.0, 3.0), ZERO3, 1e-3).state

    rate = n / best_of(steps)
    print(f"stepper with friction: {rate:,.0f} steps/s = {1e6 / rate:.1f} µs/step "
          f"(target >= 50,000/s: ratio {rate / 50000:.2f})")
    for law_name in LAWS:
        law = make_law(ControllerConfig(law=law_name, estimate=ROUGH_MODEL))
        law.reset(0.0, (0.6, -0.4, 0.0), ZERO3)
        m = 5000

        def updates(law=law, m=m):
            for k in range(m):
                law.update(k * 1e-3, 1e-3, (0.6 + 1e-4 * k, -0.4, 0.0), (0.1, 0.0, 0.0))

        us = best_of(updates, 3) / m * 1e6
        print(f"law {law_name:17s}: {us:6.1f} µs/update (target <= 50 µs: ratio "
              f"{50 / us:.2f})")
    compiled = {law: loop_speed(law, 20.0, repeats=3) for law in ("slotine_li", "fpt_svd")}
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    child = subprocess.run([sys.executable, "-c", "import json; from benchmarks.bench_core "
                            "import loop_speed; print(json.dumps({law: loop_speed(law, 5.0, 1) "
                            "for law in ('slotine_li', 'fpt_svd')}))"], env=env, check=True,
                           capture_output=True, text=True)
    plain = json.loads(child.stdout.strip().splitlines()[-1])
    for law, speed in compiled.items():
        print(f"in-process loop {law:10s}: compiled {speed:,.0f}x real time (target >= 500x: "
              f"ratio {speed / 500:.2f}); uncompiled {plain[law]:.1f}x; compiled / uncompiled "
              f"{speed / plain[law]:.0f} (target >= 10)")


def loop_speed(law_name: str, duration: float, repeats: int) -> float:
    """Simulated seconds per wall second of the in-process loop (friction, rough model)."""
    def loop():
        run_closed_loop(PlantStepper(PlantConfig(friction_enabled=True)),
                        make_law(ControllerConfig(law=law_name, estimate=ROUGH_MODEL)),
                        PlantState.make((0.6, -0.4, 0.0)), duration)

    loop()  # compiled (or loaded from the cache) before it is timed
    return duration / best_of(loop, repeats)

if __name__ == "__main__":
    main()
