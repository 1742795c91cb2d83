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
    keys = ("q", "qd", "effort", "disturbance", "friction", "bristle_state", "q_nominal",
            "qd_nominal")
    rows = {k: [] for k in keys}  # lists of tuples: cheaper per step than array writes
    appends = [rows[k].append for k in keys]
    internals_rows = []
    state = initial
    law.reset(0.0, state.q, state.qd)
    previous_ns = None
    zero = ZERO3
    for n in range(steps):
        t_ns = n * dt_ns
        t = t_ns / 1e9
        period = (t_ns - previous_ns) / 1e9 if previous_ns is not None else dt
        previous_ns = t_ns
        out = law.update(t, period, state.q, state.qd)
        drive, _ = saturate(out.effort, effort_limit)
        dist = tuple(disturbance(t)) if disturbance is not None else zero
        result = stepper.step(state, drive, dist, dt)
        add_q, add_qd, add_drive, add_dist, add_f, add_z, add_qn, add_qdn = appends
        add_q(state.q)
        add_qd(state.qd)
        add_drive(drive)
        add_dist(dist)
        add_f(result.friction)
        add_z(state.bristle_state)
        add_qn(out.q_nominal)
        add_qdn(out.qd_nominal)
        internals_rows.append(out.internals)
        state = result.state
        if progress is not None and (n + 1) % 1000 == 0:
            progress(n + 1, steps)
    arrays = {k: np.array(v, dtype=float).reshape(steps, 3) for k, v in rows.items()}
    names = dict.fromkeys(name for row in internals_rows for name in row)  # ordered union
    internals = {name: np.array([row.get(name, np.nan) for row in internals_rows], dtype=float)
                 for name in names}
    return LoopResult(t=np.arange(steps) * dt_ns / 1e9, internals=internals, **arrays)
