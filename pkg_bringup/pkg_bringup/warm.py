"""Compiles (or loads) every kernel of the numeric core and each compiled loop once, so that a
fresh checkout's first runs start as fast as later ones (``scripts/test.sh`` runs it first):

    python -m pkg_bringup.warm
"""

from __future__ import annotations

import time


def warm_cache() -> float:
    """Every built-in law's loop, with and without friction, under a sine disturbance; the
    seconds it took (about 11 s the first time, 0.4 s from the cache)."""
    from pkg_controllers.closed_loop import run_closed_loop
    from pkg_controllers.laws import BUILTIN, ControllerConfig, make_law
    from pkg_disturbance.profiles import DisturbanceConfig, make_profile
    from pkg_plant.params import PlantConfig
    from pkg_plant.stepper import PlantState, PlantStepper

    start = time.perf_counter()
    for friction in (False, True):
        for law in BUILTIN:
            run_closed_loop(PlantStepper(PlantConfig(friction_enabled=friction)),
                            make_law(ControllerConfig(law=law)),
                            PlantState.make((0.6, -0.4, 0.0)), 0.002,
                            disturbance=make_profile(DisturbanceConfig(profile="sine")))
    return time.perf_counter() - start


if __name__ == "__main__":
    print(f"compiled core: ready in {warm_cache():.1f} s (kernels cached on disk)")
