"""The closed loop in one process, without ROS: the oracle for the lockstep graph.

Step n: the :class:`LawRunner` answers the state at t_n (with the drive applied over the last
step, as the state message carries it), then the plant's own protocol integrates with that
command and the disturbance for t_n. Times are n·dt_ns integer nanoseconds, as the graph stamps
them, and both sides are the graph's own classes, so the two runs are bit-identical. A state
that leaves the plant's bounds ends the run early: ``failure`` says why.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass
from itertools import chain
from typing import Callable

import numpy as np
from pkg_plant.protocol import PlantRun
from pkg_plant.run_settings import RunSettings
from pkg_plant.stepper import ZERO3, PlantState, PlantStepper

from .law_runner import LawRunner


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
    failure: str | None = None  # why the run ended early (the plant's bounds), or None

    def tracking_error(self) -> np.ndarray:
        return self.q - self.q_nominal


def run_closed_loop(stepper: PlantStepper, law, initial: PlantState, duration: float,
                    dt: float = 0.001, disturbance: Callable[[float], tuple] | None = None,
                    effort_limit: float = 1.0e5, progress: Callable[[int, int], None] | None
                    = None, settings: RunSettings | None = None) -> LoopResult:
    """``settings``: the plant's run settings (bounds, its own effort limit); by default
    those of a plant node with this ``dt`` and ``duration``."""
    settings = settings or RunSettings(duration=duration, dt=dt, effort_limit=effort_limit)
    plant = PlantRun(stepper, settings.validate(), initial)
    runner = LawRunner(law, effort_limit, dt)
    steps = round(duration / dt)
    keys = ("q", "qd", "effort", "disturbance", "friction", "bristle_state", "q_nominal",
            "qd_nominal")
    rows = {k: [] for k in keys}  # lists of tuples: cheaper per step than array writes
    add_q, add_qd, add_drive, add_dist, add_f, add_z, add_qn, add_qdn = (
        rows[k].append for k in keys)
    internals_rows = []
    failure = None
    for n in range(steps):
        t_ns = plant.t_ns
        state = plant.state
        answer = runner.answer(t_ns, state.q, state.qd, plant.drive if n else None)
        dist = tuple(disturbance(t_ns / 1e9)) if disturbance is not None else ZERO3
        out = plant.advance(answer.effort, dist)
        add_q(state.q)
        add_qd(state.qd)
        add_drive(plant.drive)
        add_dist(dist)
        add_f(out.friction)
        add_z(out.bristle_state)
        add_qn(answer.output.q_nominal)
        add_qdn(answer.output.qd_nominal)
        internals_rows.append(answer.output.internals)
        if out.failure is not None:
            failure = out.failure
            break
        if progress is not None and (n + 1) % 1000 == 0:
            progress(n + 1, steps)
    count = len(internals_rows)
    arrays = {k: np.fromiter(chain.from_iterable(v), dtype=float, count=3 * count)
              .reshape(count, 3) for k, v in rows.items()}  # half np.array's time
    return LoopResult(t=np.arange(count) * settings.dt_ns / 1e9,
                      internals=_internals_table(internals_rows), failure=failure, **arrays)


def _internals_table(rows: list) -> dict:
    """name -> (N,) array over the rows' dicts; NaN where a row lacks a name."""
    names = tuple(rows[0]) if rows else ()
    if names and set(map(len, rows)) == {len(names)}:  # the usual case: one set of names
        getter = operator.itemgetter(*names)
        try:
            table = np.fromiter(chain.from_iterable(map(getter, rows)) if len(names) > 1
                                else map(getter, rows), dtype=float,
                                count=len(rows) * len(names)).reshape(len(rows), -1)
            columns = table.T.copy()  # each name its own contiguous row
            return {name: columns[k] for k, name in enumerate(names)}
        except KeyError:
            pass
    names = dict.fromkeys(name for row in rows for name in row)  # ordered union
    return {name: np.array([row.get(name, np.nan) for row in rows], dtype=float)
            for name in names}
