"""The in-process closed loop as one compiled function, for the built-in laws.

The same steps as :func:`pkg_controllers.closed_loop.run_closed_loop`'s Python loop, which
stays the definition: :class:`LawRunner`'s rules (restart at the first state and after a
non-finite command, dt from the stamps, the applied drive heard first, saturation) and
:class:`PlantRun`'s (transport delay, saturation, ``saturation_limit``, the state's bounds),
calling the very step kernels the laws' classes call (:func:`euler_step`,
:func:`slotine_li_step`, :func:`fpt_svd_step`, :func:`rfpt_terms`) and the FPT family's state
rules (:mod:`pkg_controllers.iteration`). Each law's loop is its law's step between the shared
:func:`_begin`, :func:`_clock` and :func:`_advance`. A test holds the two loops equal bit for
bit. Plug-in laws, subclasses of the built-in ones among them, run the Python loop.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pkg_common.jit import compiled
from pkg_plant.stepper import (
    clip_kernel,
    euler_step,
    limit_steps_kernel,
    through_delay_kernel,
    within_bounds_kernel,
)

from .fpt_svd import FptSvd, FptSvdLaw, fpt_svd_step
from .iteration import iteration_start
from .law_runner import runner_command_kernel
from .rfpt import Rfpt, rfpt_terms
from .robust_slotine_li import DeadZone, EModification, Projection, SigmaModification
from .slotine_li import AdaptiveSlotineLi, FixedSlotineLi, SlotineLi, slotine_li_step

SLOTINE_LI, FPT_SVD, RFPT = 0, 1, 2  # the law kernels
INTERNALS = {SLOTINE_LI: ("p_hat_1", "p_hat_2", "p_hat_3", "S_1", "S_2", "S_3"),
             FPT_SVD: ("alpha", "alpha_raw", "lambda", "K_n", "xi", "deformed_1", "deformed_2",
                       "deformed_3", "out_of_region"),
             RFPT: ("h_norm", "sigma", "deformed_1", "deformed_2", "deformed_3", "out_of_region")}
NO_FAILURE, SATURATED, LEFT_BOUNDS = 0, 1, 2  # how the loop ended


class LoopRules(NamedTuple):
    """The plant's and the law runner's numbers for the loop (RunSettings, LawRunner)."""

    dt: float  # [s] the plant's step
    dt_ns: int  # [ns] the same, as the stamps count it
    effort_limit: float  # the plant's saturation of the drive
    saturation_limit: float  # [s] at that limit before the run fails
    max_position: float  # the state's bounds [rad | m]
    max_velocity: float  # [rad/s | m/s]
    delay_steps: int  # transport delay of the command [steps]
    runner_effort_limit: float  # the law runner's saturation of a command
    observe_applied: bool  # the law hears the drive the plant applied
    nominal_dt: float  # [s] the runner's dt at a (re)start


class LoopCarry(NamedTuple):
    """What a step of the loop hands the next (the law's own state aside)."""

    n: int  # the step
    ended: int  # NO_FAILURE, SATURATED or LEFT_BOUNDS
    at_limit: int  # [steps] the drive held at the plant's effort limit so far
    restart: bool  # the runner (re)starts the law at step n
    last_t_ns: int  # [ns] the stamp the law last answered
    state: tuple  # the plant's (q, q̇, z) at step n
    applied: tuple  # the drive the plant applied over step n - 1


#: The built-in laws this module runs, by their exact class: a subclass may step otherwise.
KINDS = {SlotineLi: SLOTINE_LI, AdaptiveSlotineLi: SLOTINE_LI, FixedSlotineLi: SLOTINE_LI,
         SigmaModification: SLOTINE_LI, EModification: SLOTINE_LI, DeadZone: SLOTINE_LI,
         Projection: SLOTINE_LI, FptSvd: FPT_SVD, FptSvdLaw: FPT_SVD, Rfpt: RFPT}


def law_kernel(law):
    """(kind, its arguments: the law's ``loop_args()``) for a built-in law this module runs,
    or None."""
    kind = KINDS.get(type(law))
    return None if kind is None else (kind, law.loop_args())


class LoopBuffers:
    """Arrays for the loop to write into, kept by a caller that runs many loops and reads
    each one's results before the next (a sweep's batch): fresh memory costs a 20 s point
    about as much as its arithmetic (docs/decisions.md, "A point's fresh memory"). A result
    written here is valid until the next loop that is given the same buffers."""

    def __init__(self):
        self._arrays: dict = {}

    def get(self, kind: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """(rows (8, ≥steps, 3), internals (k, ≥steps)) for a loop of ``kind``."""
        rows, internals = self._arrays.get(kind, (None, None))
        if rows is None or rows.shape[1] < steps:
            rows, internals = np.empty((8, steps, 3)), np.empty((len(INTERNALS[kind]), steps))
            self._arrays[kind] = rows, internals
        return rows, internals


def run_compiled(kind, law_args, plant_args, settings, initial, disturbance, effort_limit,
                 observe_applied: bool, nominal_dt: float, steps: int,
                 buffers: LoopBuffers | None = None) -> dict:
    """The loop's arrays (and how it ended) for ``steps`` steps; ``disturbance``: (steps, 3).
    ``effort_limit``, ``observe_applied``, ``nominal_dt``: the LawRunner's. The arrays are
    views of new memory, or of ``buffers`` where given."""
    s = settings
    if buffers is None:
        rows, internals = np.empty((8, steps, 3)), np.empty((len(INTERNALS[kind]), steps))
    else:
        rows, internals = buffers.get(kind, steps)
    fixed = LoopRules(float(s.dt), int(s.dt_ns), float(s.effort_limit),
                      float(s.saturation_limit), float(s.max_position), float(s.max_velocity),
                      int(s.delay_steps), float(effort_limit), bool(observe_applied),
                      float(nominal_dt))
    state = (tuple(map(float, initial.q)), tuple(map(float, initial.qd)),
             tuple(map(float, initial.bristle_state)))
    disturbance = np.ascontiguousarray(disturbance, dtype=float)
    loop = {SLOTINE_LI: _slotine_li_loop, FPT_SVD: _fpt_svd_loop, RFPT: _rfpt_loop}[kind]
    count, ended, info, last = loop(law_args, plant_args, fixed, state, disturbance, rows,
                                    internals)
    return {"count": count, "ended": ended, "info": info, "last": last,
            "rows": rows[:, :count], "internals": {name: internals[k, :count]
                                                   for k, name in enumerate(INTERNALS[kind])}}


@compiled(inline=True)
def _plant_advance(n, command, dist, state, plant_args, fixed, in_flight, at_limit, rows):
    """PlantRun.advance for step n: (next state, the drive applied, how it ended, at_limit);
    records z_n and F_n in ``rows``."""
    dt, limit, saturation_limit = fixed.dt, fixed.effort_limit, fixed.saturation_limit
    max_position, max_velocity, delay = fixed.max_position, fixed.max_velocity, fixed.delay_steps
    q, qd, z = state
    drive = command
    if delay > 0:  # step n acts on the answer to state n - k
        drive = through_delay_kernel(in_flight, n, command)
    drive, _ = clip_kernel(drive[0], drive[1], drive[2], limit)
    for k in range(3):
        rows[2, n, k] = drive[k]
        rows[5, n, k] = z[k]
    at_limit = limit_steps_kernel(drive, limit, at_limit)
    if at_limit and at_limit * dt > saturation_limit:
        for k in range(3):
            rows[4, n, k] = 0.0
        return state, drive, 1, at_limit
    p = plant_args  # a StepperArgs
    nq, nqd, nz, forces, _ = euler_step(q, qd, z, drive, dist, dt, p.products, p.paper,
                                        p.friction_on, p.axle1, p.axle2, p.axle3, p.substeps)
    for k in range(3):
        rows[4, n, k] = forces[k]
    if not within_bounds_kernel(nq, nqd, nz, max_position, max_velocity):
        return (nq, nqd, nz), drive, 2, at_limit
    return (nq, nqd, nz), drive, 0, at_limit


@compiled(inline=True)
def _record(n, state, dist, qn, qdn, rows):
    q, qd, _ = state
    for k in range(3):
        rows[0, n, k] = q[k]
        rows[1, n, k] = qd[k]
        rows[3, n, k] = dist[k]
        rows[6, n, k] = qn[k]
        rows[7, n, k] = qdn[k]


@compiled(inline=True)
def _begin(state, plant_args, fixed, rows, disturbance):
    """(the carry at step 0: the law to be started, nothing applied yet; the run's fixed
    parts for :func:`_advance`: plant_args, fixed, the delay queue, rows, disturbance)."""
    in_flight = np.zeros((max(fixed.delay_steps, 1), 3))  # PlantRun's queue, as a ring
    return (LoopCarry(0, NO_FAILURE, 0, True, 0, state, (0.0, 0.0, 0.0)),
            (plant_args, fixed, in_flight, rows, disturbance))


@compiled(inline=True)
def _clock(carry: LoopCarry, fixed):
    """What the runner hands the law at step n: (t, dt, q, q̇), with dt = nominal_dt at a
    (re)start, else the difference of the stamps (LawRunner)."""
    t_ns = carry.n * fixed.dt_ns
    q, qd, _ = carry.state
    return (t_ns / 1e9, fixed.nominal_dt if carry.restart else (t_ns - carry.last_t_ns) / 1e9,
            q, qd)


@compiled(inline=True)
def _advance(carry: LoopCarry, effort, qn, qdn, run) -> LoopCarry:
    """The rest of step n once the law has answered ``effort``: the runner's checks, the
    record, the plant's advance. ``run``: (plant_args, fixed, in_flight, rows, disturbance)."""
    plant_args, fixed, in_flight, rows, disturbance = run
    n = carry.n
    command, restart = runner_command_kernel(effort, fixed.runner_effort_limit)
    dist = (disturbance[n, 0], disturbance[n, 1], disturbance[n, 2])
    _record(n, carry.state, dist, qn, qdn, rows)
    state, applied, ended, at_limit = _plant_advance(n, command, dist, carry.state, plant_args,
                                                     fixed, in_flight, carry.at_limit, rows)
    return LoopCarry(n + 1, ended, at_limit, restart, n * fixed.dt_ns, state, applied)


@compiled(inline=True)
def _running(carry: LoopCarry, disturbance) -> bool:
    return carry.ended == NO_FAILURE and carry.n < disturbance.shape[0]


@compiled(inline=True)
def _record_x(internals, n, first: int, x, out: bool) -> None:
    """FPT/SVD and RFPT: the deformed x and whether the step left the region of convergence,
    in ``internals``' rows first .. first + 3."""
    internals[first, n], internals[first + 1, n], internals[first + 2, n] = x
    internals[first + 3, n] = 1.0 if out else 0.0


@compiled
def _slotine_li_loop(law_args, plant_args, fixed, state, disturbance, rows, internals):
    trajectory, gains, geometry, adaptation, p_hat0 = law_args
    c, run = _begin(state, plant_args, fixed, rows, disturbance)
    p_hat = p_hat0
    while _running(c, disturbance):
        t, dt, q, qd = _clock(c, fixed)
        p_hat = p_hat0 if c.restart else p_hat  # SlotineLi.reset: p̂ back to the model's
        internals[0, c.n], internals[1, c.n], internals[2, c.n] = p_hat
        r, p_hat = slotine_li_step(t, dt, q, qd, trajectory, gains, geometry, p_hat, adaptation)
        internals[3, c.n], internals[4, c.n], internals[5, c.n] = r.s
        c = _advance(c, r.effort, r.qn, r.qdn, run)
    return c.n, c.ended, c.at_limit, c.state


@compiled
def _fpt_svd_loop(law_args, plant_args, fixed, state, disturbance, rows, internals):
    trajectory, gains, nodes, width, by_q1 = law_args
    c, run = _begin(state, plant_args, fixed, rows, disturbance)
    law = iteration_start()
    while _running(c, disturbance):
        t, dt, q, qd = _clock(c, fixed)
        law = iteration_start() if c.restart else law  # FptSvd.reset
        r, law = fpt_svd_step(t, dt, q, qd, trajectory, gains, nodes, width, by_q1, law,
                              c.applied, fixed.observe_applied)
        internals[0, c.n], internals[1, c.n], internals[2, c.n] = r.alpha, r.alpha_raw, r.lambda_n
        internals[3, c.n], internals[4, c.n] = r.k_n, r.xi
        _record_x(internals, c.n, 5, law.x, r.out)
        c = _advance(c, r.effort, r.qn, r.qdn, run)
    return c.n, c.ended, c.at_limit, c.state


@compiled
def _rfpt_loop(law_args, plant_args, fixed, state, disturbance, rows, internals):
    trajectory, gains = law_args
    c, run = _begin(state, plant_args, fixed, rows, disturbance)
    law = iteration_start()
    while _running(c, disturbance):
        t, dt, q, qd = _clock(c, fixed)
        law = iteration_start() if c.restart else law  # Rfpt.reset
        r, law = rfpt_terms(t, dt, q, qd, trajectory, gains, law, c.applied,
                            fixed.observe_applied)
        internals[0, c.n], internals[1, c.n] = r.h_norm, r.sigma
        _record_x(internals, c.n, 2, law.x, r.out)
        c = _advance(c, r.effort, r.qn, r.qdn, run)
    return c.n, c.ended, c.at_limit, c.state
