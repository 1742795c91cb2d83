"""Pure-Python speed: the plant stepper and each law's update, and the in-process loop.

Prints figures and their ratios to the targets, measured in this one run:
stepper >= 50,000 steps/s; law update <= 50 µs; in-process closed loop >= 40x real time.
"""

from __future__ import annotations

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
    for law_name in ("slotine_li", "fpt_svd"):
        duration = 5.0

        def loop(law_name=law_name, duration=duration):
            run_closed_loop(PlantStepper(PlantConfig(friction_enabled=True)),
                            make_law(ControllerConfig(law=law_name, estimate=ROUGH_MODEL)),
                            PlantState.make((0.6, -0.4, 0.0)), duration)

        speed = duration / best_of(loop, 2)
        print(f"in-process loop {law_name:10s}: {speed:.1f}x real time "
              f"(target >= 40x: ratio {speed / 40:.2f})")


if __name__ == "__main__":
    main()
