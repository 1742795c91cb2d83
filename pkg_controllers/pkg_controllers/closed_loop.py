"""The closed loop in one process, without ROS: the oracle for the lockstep graph.

Step n: the :class:`LawRunner` answers the state at t_n (with the drive applied over the last
step, as the state message carries it), then the plant's own protocol integrates with that
command and the disturbance for t_n. Times are n·dt_ns integer nanoseconds, as the graph stamps
them, and both sides are the graph's own classes, so the two runs are bit-identical. A state
that leaves the plant's bounds ends the run early: ``failure`` says why.
"""

from __future__ import annotations

from array import array
from dataclasses import dataclass
from typing import Callable

import numpy as np
from pkg_plant.protocol import PlantRun, bounds_failure, saturation_failure
from pkg_plant.run_settings import RunSettings
from pkg_plant.stepper import ZERO3, PlantState, PlantStepper

from pkg_common import jit

from .compiled_loop import LEFT_BOUNDS, SATURATED, LoopBuffers, law_kernel, run_compiled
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
                    = None, settings: RunSettings | None = None,
                    observe_applied: bool = True, compiled: bool = True,
                    buffers: LoopBuffers | None = None) -> LoopResult:
    """``settings``: the plant's run settings (bounds, its own effort limit); by default
    those of a plant node with this ``dt`` and ``duration``. ``observe_applied``: the
    controller's parameter of that name (:class:`LawRunner`). ``compiled``: a built-in law
    with a kernel runs the whole loop compiled (:mod:`.compiled_loop`, equal bit for bit);
    false, with ``progress`` or with numba disabled, every law runs the loop below, step by
    step. ``buffers``: where the compiled loop writes (:class:`LoopBuffers`); the result's
    arrays are then valid until the next loop given them."""
    settings = settings or RunSettings(duration=duration, dt=dt, effort_limit=effort_limit)
    plant = PlantRun(stepper, settings.validate(), initial)
    steps = round(duration / dt)
    # Uncompiled (NUMBA_DISABLE_JIT=1) the step loop below is the faster of the two.
    kernel = law_kernel(law) if compiled and progress is None and jit.ENABLED else None
    if kernel is not None:
        return _compiled_run(kernel, stepper, plant, settings, initial, disturbance,
                             effort_limit, observe_applied, dt, steps, buffers)
    runner = LawRunner(law, effort_limit, dt, observe_applied)
    keys = ("q", "qd", "effort", "disturbance", "friction", "bristle_state", "q_nominal",
            "qd_nominal")
    # Flat C arrays of doubles: the step's tuples are freed at once and their memory reused.
    # Lists of 20,000 tuples kept every step's objects alive: that made a 20 s FPT/SVD point
    # 10-20 % slower (new memory each step), and np.array of them took 2.7 ms per series.
    rows = {k: array("d") for k in keys}
    add_q, add_qd, add_drive, add_dist, add_f, add_z, add_qn, add_qdn = (
        rows[k].extend for k in keys)
    internals = _InternalsRecorder()
    failure = None
    count = 0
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
        internals.add(answer.output.internals)
        count += 1
        if out.failure is not None:
            failure = out.failure
            break
        if progress is not None and (n + 1) % 1000 == 0:
            progress(n + 1, steps)
    arrays = {}
    for k, values in rows.items():
        if len(values) != 3 * count:
            raise ValueError(f"closed loop: {k} does not have 3 values per step")
        arrays[k] = np.frombuffer(values, dtype=float).reshape(count, 3)
    return LoopResult(t=np.arange(count) * settings.dt_ns / 1e9, internals=internals.table(),
                      failure=failure, **arrays)


def disturbance_table(disturbance, times_ns: np.ndarray) -> np.ndarray:
    """(N, 3): the profile at each t_n, by its own compiled ``table`` where it has one
    (pkg_disturbance.profiles), else called once per step as the Python loop calls it."""
    table = getattr(disturbance, "table", None)
    if disturbance is None:
        return np.zeros((len(times_ns), 3))
    if table is not None:
        return table(times_ns)
    return np.array([tuple(disturbance(t / 1e9)) for t in times_ns.tolist()], dtype=float
                    ).reshape(len(times_ns), 3)


def _compiled_run(kernel, stepper, plant, settings, initial, disturbance, effort_limit,
                  observe_applied, nominal_dt, steps, buffers) -> LoopResult:
    kind, law_args = kernel
    times_ns = np.arange(steps, dtype=np.int64) * settings.dt_ns
    out = run_compiled(kind, law_args, stepper.kernel_args, settings, initial,
                       disturbance_table(disturbance, times_ns), effort_limit, observe_applied,
                       nominal_dt, steps, buffers)
    count, rows = out["count"], out["rows"]
    failure = None
    if out["ended"] == SATURATED:
        failure = saturation_failure(settings, tuple(rows[2, -1]), out["info"], count - 1)
    elif out["ended"] == LEFT_BOUNDS:
        failure = bounds_failure(settings, PlantState(*out["last"]), count - 1)
    arrays = {k: rows[i] for i, k in enumerate(  # views: no second copy of fresh memory
        ("q", "qd", "effort", "disturbance", "friction", "bristle_state", "q_nominal",
         "qd_nominal"))}
    return LoopResult(t=np.arange(count) * settings.dt_ns / 1e9, internals=out["internals"],
                      failure=failure, **arrays)


class _InternalsRecorder:
    """The laws' internals per step: one flat array while every step has the same names in
    the same order (the usual case), dicts from the first step that does not."""

    def __init__(self):
        self.names: tuple | None = None
        self.values = array("d")
        self.rows: list | None = None  # the fallback

    def add(self, internals: dict) -> None:
        if self.rows is not None:
            self.rows.append(internals)
        elif self.names is None:
            self.names = tuple(internals)
            self.values.extend(internals.values())
        elif tuple(internals) == self.names:
            self.values.extend(internals.values())
        else:
            k = len(self.names)
            self.rows = [dict(zip(self.names, self.values[i:i + k]))
                         for i in range(0, len(self.values), k)]
            self.rows.append(internals)

    def table(self) -> dict:
        if self.rows is not None:
            return _internals_table(self.rows)
        if not self.names:
            return {}
        columns = np.frombuffer(self.values, dtype=float).reshape(-1, len(self.names)).T.copy()
        return {name: columns[k] for k, name in enumerate(self.names)}


def _internals_table(rows: list) -> dict:
    """name -> (N,) array over the rows' dicts (their ordered union); NaN where a row lacks
    a name."""
    names = dict.fromkeys(name for row in rows for name in row)
    return {name: np.array([row.get(name, np.nan) for row in rows], dtype=float)
            for name in names}
