"""Compiles (or loads) every kernel of the numeric core and each compiled loop once, so that a
fresh checkout's first runs start as fast as later ones, and builds the nodes' kernels ahead
of time (:mod:`pkg_common.aot`) so that a node starts without numba (``scripts/test.sh`` runs
it first):

    python -m pkg_bringup.warm
"""

from __future__ import annotations

import sys
import time


def warm_cache() -> float:
    """Every built-in law's loop, compiled and step by step (the calls the nodes make), with
    and without friction, under a sine disturbance; the seconds it took (about 11 s the first
    time, 0.4 s from the cache)."""
    from pkg_controllers.closed_loop import run_closed_loop
    from pkg_controllers.laws import BUILTIN, ControllerConfig, make_law
    from pkg_controllers.trajectory import NominalTrajectory
    from pkg_disturbance.profiles import DisturbanceConfig, make_profile
    from pkg_plant.params import PlantConfig
    from pkg_plant.stepper import PlantState, PlantStepper

    start = time.perf_counter()
    NominalTrajectory().sample(0.0)  # the analysis and the live view draw q^N(t)
    for friction in (False, True):
        for law in BUILTIN:
            for compiled in (True, False):
                run_closed_loop(PlantStepper(PlantConfig(friction_enabled=friction)),
                                make_law(ControllerConfig(law=law)),
                                PlantState.make((0.6, -0.4, 0.0)), 0.002,
                                disturbance=make_profile(DisturbanceConfig(profile="sine")),
                                compiled=compiled)
    return time.perf_counter() - start


def main() -> int:
    from pkg_common import aot, jit

    print(f"compiled core: ready in {warm_cache():.1f} s (kernels cached on disk)")
    if not jit.ENABLED:
        print("compiled core: NUMBA_DISABLE_JIT is set; nothing built ahead of time")
        return 0
    if aot.load():
        print(f"ahead of time: {aot.DIRECTORY} is current")
        return 0
    start = time.perf_counter()
    try:
        path = aot.build(jit.kernels())
    except Exception as err:  # noqa: BLE001 - no C compiler, no Python headers: the JIT serves
        print(f"ahead of time: not built ({type(err).__name__}: {err}); the nodes will load "
              "numba's cached kernels instead (0.65 s more at start-up)", file=sys.stderr)
        return 0
    print(f"ahead of time: {path.name} built in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
