"""Compiles (or loads) every kernel of the numeric core and each compiled loop once, so that a
fresh checkout's first runs start as fast as later ones, and builds the nodes' kernels ahead
of time (:mod:`pkg_common.aot`) so that a node starts without numba (``scripts/test.sh`` runs
it first):

    python -m pkg_bringup.warm [--nodes]

``--nodes``: only the calls a node makes and the ahead-of-time module (the main job's set-up:
about half the compile on a fresh checkout); the in-process loops then compile at their first
use, into the same cache.
"""

from __future__ import annotations

import sys
import time


def warm_cache(loops: bool = True) -> float:
    """Every built-in law's loop step by step (the calls the nodes make) and, with ``loops``,
    compiled, with and without friction, under a sine disturbance; the seconds it took."""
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
            for compiled in (True, False) if loops else (False,):
                run_closed_loop(PlantStepper(PlantConfig(friction_enabled=friction)),
                                make_law(ControllerConfig(law=law)),
                                PlantState.make((0.6, -0.4, 0.0)), 0.002,
                                disturbance=make_profile(DisturbanceConfig(profile="sine")),
                                compiled=compiled)
    return time.perf_counter() - start


def main(argv=None) -> int:
    from pkg_common import aot, jit

    argv = sys.argv[1:] if argv is None else argv
    if argv not in ([], ["--nodes"]):
        print("usage: python -m pkg_bringup.warm [--nodes]", file=sys.stderr)
        return 2
    loops = not argv
    what = "" if loops else " for the nodes (the in-process loops compile at their first use)"
    print(f"compiled core{what}: ready in {warm_cache(loops):.1f} s (kernels cached on disk)")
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
