"""The closed loop in one process, without ROS: the oracle for the lockstep graph.

Step n: the law answers the state at t_n, the plant integrates with that drive and the
disturbance for t_n. Times are n·dt_ns integer nanoseconds, as the graph stamps them, so the
two runs see bit-identical inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from pkg_plant.stepper import ZERO3, PlantState, PlantStepper, saturate


@dataclass(frozen=True)
class LoopResult:
    t: np.ndarray  # (N,) [s]
    q: np.ndarray  # (N, 3) measured positions at t_n
    qd: np.ndarray  # (N, 3)
    effort: np.ndarray  # (N, 3) drive Q_n applied over step n (after saturation)
    disturbance: np.ndarray  # (N, 3)
    friction: np.ndarray  # (N, 3) LuGre F_n
    bristle_state: np.ndarray  # (N, 3) z_n
    q_nominal: np.ndarray  # (N, 3)
    qd_nominal: np.ndarray  # (N, 3)
    internals: dict  # name -> (N,) array

    def tracking_error(self) -> np.ndarray:
        return self.q - self.q_nominal


def run_closed_loop(stepper: PlantStepper, law, initial: PlantState, duration: float,
                    dt: float = 0.001, disturbance: Callable[[float], tuple] | None = None,
                    effort_limit: float = 1.0e5, progress: Callable[[int, int], None] | None
                    = None) -> LoopResult:
    dt_ns = round(dt * 1e9)
    steps = round(duration / dt)
    rows = {k: np.empty((steps, 3)) for k in ("q", "qd", "effort", "disturbance", "friction",
                                              "bristle_state", "q_nominal", "qd_nominal")}
    internals: dict[str, np.ndarray] = {}
    state = initial
    law.reset(0.0, state.q, state.qd)
    previous_ns = None
    for n in range(steps):
        t_ns = n * dt_ns
        t = t_ns / 1e9
        period = (t_ns - previous_ns) / 1e9 if previous_ns is not None else dt
        previous_ns = t_ns
        out = law.update(t, period, state.q, state.qd)
        drive, _ = saturate(out.effort, effort_limit)
        dist = tuple(disturbance(t)) if disturbance is not None else ZERO3
        result = stepper.step(state, drive, dist, dt)
        for key, value in (("q", state.q), ("qd", state.qd), ("effort", drive),
                           ("disturbance", dist), ("friction", result.friction),
                           ("bristle_state", state.bristle_state), ("q_nominal", out.q_nominal),
                           ("qd_nominal", out.qd_nominal)):
            rows[key][n] = value
        for name, value in out.internals.items():
            internals.setdefault(name, np.full(steps, np.nan))[n] = value
        state = result.state
        if progress is not None and (n + 1) % 1000 == 0:
            progress(n + 1, steps)
    return LoopResult(t=np.arange(steps) * dt_ns / 1e9, internals=internals, **rows)
