"""The in-process closed loop as one compiled function, for the built-in laws.

The same steps as :func:`pkg_controllers.closed_loop.run_closed_loop`'s Python loop, which
stays the definition: :class:`LawRunner`'s rules (restart at the first state and after a
non-finite command, dt from the stamps, the applied drive heard first, saturation) and
:class:`PlantRun`'s (transport delay, saturation, ``saturation_limit``, the state's bounds),
calling the very kernels the nodes call (:func:`euler_step`, :func:`slotine_li_terms`,
:func:`gradient_step`, :func:`fpt_svd_step`, :func:`rfpt_terms`) and the FPT family's state
rules (:mod:`pkg_controllers.iteration`). A test holds the two loops equal bit for bit.
Plug-in laws, and the built-in laws without a kernel here, run the Python loop.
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
from .slotine_li import SlotineLi, adaptation_step, slotine_li_terms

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


def law_kernel(law):
    """(kind, its arguments) for a built-in law this module runs, or None. A subclass that
    changes how the law steps (``update``, ``adapted``, ``reset``) runs the Python loop."""
    kind = type(law)
    if isinstance(law, SlotineLi) and kind.update is SlotineLi.update and \
            kind.adapted is SlotineLi.adapted and kind.reset is SlotineLi.reset:
        return SLOTINE_LI, law.loop_args()  # Slotine-Li and its robust variants
    if kind in (FptSvd, FptSvdLaw):
        return FPT_SVD, law.loop_args()
    if kind is Rfpt:
        return RFPT, law.loop_args()
    return None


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
    if kind == SLOTINE_LI:
        trajectory, gains, geometry, gain_inv, adapt, p_hat0, rule, params = law_args
        count, ended, info, last = _slotine_li_loop(
            trajectory, gains, geometry, gain_inv, adapt, p_hat0, rule, params, plant_args, fixed,
            state, np.ascontiguousarray(disturbance, dtype=float), rows, internals)
    elif kind == FPT_SVD:
        trajectory, gains, nodes, width, by_q1 = law_args
        count, ended, info, last = _fpt_svd_loop(
            trajectory, gains, nodes, width, by_q1, plant_args, fixed, state,
            np.ascontiguousarray(disturbance, dtype=float), rows, internals)
    else:
        trajectory, gains = law_args
        count, ended, info, last = _rfpt_loop(
            trajectory, gains, plant_args, fixed, state,
            np.ascontiguousarray(disturbance, dtype=float), rows, internals)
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
def _step(n, effort, state, qn, qdn, run, at_limit):
    """The rest of step n once the law has answered: the runner's checks, the record, the
    plant's advance. ``run``: (plant_args, fixed, in_flight, rows, disturbance). Returns
    (next state, drive applied, how it ended, at_limit, restart the law)."""
    plant_args, fixed, in_flight, rows, disturbance = run
    command, restart = runner_command_kernel(effort, fixed.runner_effort_limit)
    dist = (disturbance[n, 0], disturbance[n, 1], disturbance[n, 2])
    _record(n, state, dist, qn, qdn, rows)
    state, applied, ended, at_limit = _plant_advance(n, command, dist, state, plant_args, fixed,
                                                     in_flight, at_limit, rows)
    return state, applied, ended, at_limit, restart


@compiled(inline=True)
def _runner_dt(restart: bool, t_ns: int, last_t_ns: int, nominal_dt: float) -> float:
    """LawRunner's dt: nominal_dt at a (re)start, else the difference of the stamps."""
    return nominal_dt if restart else (t_ns - last_t_ns) / 1e9


@compiled(inline=True)
def _record_x(internals, n, first: int, x, out: bool) -> None:
    """FPT/SVD and RFPT: the deformed x and whether the step left the region of convergence,
    in ``internals``' rows first .. first + 3."""
    internals[first, n], internals[first + 1, n], internals[first + 2, n] = x
    internals[first + 3, n] = 1.0 if out else 0.0


@compiled
def _slotine_li_loop(trajectory, gains, geometry, gain_inv, adapt, p_hat0, rule, params,
                     plant_args, fixed, state, disturbance, rows, internals):
    run = (plant_args, fixed, np.zeros((max(fixed.delay_steps, 1), 3)), rows, disturbance)
    n, ended, at_limit, restart, last_t_ns, p_hat = 0, 0, 0, True, 0, p_hat0
    while n < disturbance.shape[0] and ended == 0:
        t_ns = n * fixed.dt_ns
        t, dt = t_ns / 1e9, _runner_dt(restart, t_ns, last_t_ns, fixed.nominal_dt)
        if restart:  # SlotineLi.reset: p̂ back to the model's
            p_hat, restart = p_hat0, False
        q, qd, _ = state
        effort, qn, qdn, _, s, ys = slotine_li_terms(t, trajectory, q, qd, gains, p_hat,
                                                     geometry)
        internals[0, n], internals[1, n], internals[2, n] = p_hat
        internals[3, n], internals[4, n], internals[5, n] = s
        if adapt:
            p_hat = adaptation_step(rule, p_hat, ys, s, dt, gain_inv, params)
        state, _, ended, at_limit, restart = _step(n, effort, state, qn, qdn, run, at_limit)
        last_t_ns, n = t_ns, n + 1
    return n, ended, at_limit, state


@compiled
def _fpt_svd_loop(trajectory, gains, nodes, width, by_q1, plant_args, fixed, state,
                  disturbance, rows, internals):
    run = (plant_args, fixed, np.zeros((max(fixed.delay_steps, 1), 3)), rows, disturbance)
    n, ended, at_limit, restart, last_t_ns = 0, 0, 0, True, 0
    law, applied = iteration_start(), (0.0, 0.0, 0.0)
    while n < disturbance.shape[0] and ended == 0:
        t_ns = n * fixed.dt_ns
        t, dt = t_ns / 1e9, _runner_dt(restart, t_ns, last_t_ns, fixed.nominal_dt)
        if restart:  # FptSvd.reset
            law, restart = iteration_start(), False
        q, qd, _ = state
        r, law = fpt_svd_step(t, dt, q, qd, trajectory, gains, nodes, width, by_q1, law,
                              applied, fixed.observe_applied)
        internals[0, n], internals[1, n], internals[2, n] = r.alpha, r.alpha_raw, r.lambda_n
        internals[3, n], internals[4, n] = r.k_n, r.xi
        _record_x(internals, n, 5, law.x, r.out)
        state, applied, ended, at_limit, restart = _step(n, r.effort, state, r.qn, r.qdn, run,
                                                         at_limit)
        last_t_ns, n = t_ns, n + 1
    return n, ended, at_limit, state


@compiled
def _rfpt_loop(trajectory, gains, plant_args, fixed, state, disturbance, rows, internals):
    run = (plant_args, fixed, np.zeros((max(fixed.delay_steps, 1), 3)), rows, disturbance)
    n, ended, at_limit, restart, last_t_ns = 0, 0, 0, True, 0
    law, applied = iteration_start(), (0.0, 0.0, 0.0)
    while n < disturbance.shape[0] and ended == 0:
        t_ns = n * fixed.dt_ns
        t, dt = t_ns / 1e9, _runner_dt(restart, t_ns, last_t_ns, fixed.nominal_dt)
        if restart:  # Rfpt.reset
            law, restart = iteration_start(), False
        q, qd, _ = state
        r, law = rfpt_terms(t, dt, q, qd, trajectory, gains, law, applied,
                            fixed.observe_applied)
        internals[0, n], internals[1, n] = r.h_norm, r.sigma
        _record_x(internals, n, 2, law.x, r.out)
        state, applied, ended, at_limit, restart = _step(n, r.effort, state, r.qn, r.qdn, run,
                                                         at_limit)
        last_t_ns, n = t_ns, n + 1
    return n, ended, at_limit, state
