"""The FPT/SVD adaptive controller (sections 2 and 4).

Per control step n, with the measured (q, q̇) at t_n:

    q̈^d_n  = q̈^N - D(q̇ - q̇^N) - P(q - q^N) - (I/2) ∫ (q - q^N) dt           (16)
             P = 3Λ², I = Λ³, D = 3Λ (the (Λ + d/dt)³ prescription, I/2 as printed)
    q̈_r    = (q̇_n - q̇_{n-1}) / dt       realised response to the last input x_{n-1}
    ξ_n    = ‖q̈^d_n - q̈_r‖
    λ_n    = (1 + ε1) + (ε2 - 1 - ε1) s ξ_n / (1 + s ξ_n)                  regulating factor
    q̈^d*_n = (1 - λ_n) q̈_r + λ_n q̈^d_n
    c_l    = u^(l)ᵀ (q̈^d*_n - q̈_r)                                                     (9)
    α_n    = min(α_max, K_n D_min / (√3 max_l |c_l|)),  K_n = K [0.6 + 0.4 · 100 / (n + 100)]
    buf_n  = β buf_{n-1} + α_n,  α used = (1 - β) buf_n                   forgetting buffer
    x_n    = x_{n-1} + α Σ_l D_ll⁻¹ c_l v^(l)                                         (6), (8)
    Q_n    = 10 x_n + 10                                     the affine model in the loop

U, D, V come from :class:`SvdGrid` (10·Ĥ⁻¹ on the grid, computed once). The buffer starts at
α_0 / (1 - β) so that the first step uses α_0. The bound α_max (default 1; 0 = none) reads the
paper's "0 < α < 2" after (7) and "K is the maximum allowable step length" before (9): without
it every step is ≈ K long in x whatever the error, and the command chatters (docs/decisions.md).

Held commands: when the plant reports (in the state's effort) a drive other than the law's last
command, the iteration continues from the x that the affine model maps to the applied drive,
x = (Q - 10) / 10, so that the response it measures is the response to what acted
(:mod:`pkg_controllers.iteration`, which RFPT shares). In lockstep the two are equal and nothing
changes. When x leaves ``x_limit`` or turns non-finite,
or Q needs clipping to ``effort_limit``, the law is out of its region of convergence: it
reports ``out_of_region`` = 1, restarts the iteration from x = q̈^d and keeps Q finite and
within the limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import NamedTuple

from pkg_common.jit import compiled
from pkg_common.validation import (
    ParameterError,
    require_choice,
    require_nonnegative,
    require_positive,
)
from pkg_plant.params import PlantParams

from . import iteration
from .iteration import ZERO3, IterationState
from .law import LawConfig, LawOutput
from .svd_grid import PAPER_GRID, SvdGrid, blend_kernel
from .trajectory import NominalTrajectory, sample_kernel

# refresh_first: buf_n = β buf_{n-1} + α_n, then α = (1-β) buf_n (default; docs/decisions.md).
# 'use_first': α = (1-β) buf_n, then buf_{n+1} = β buf_n + α_n, the literal order of the text;
# it applies the α of the previous step to the current c, so the step is no longer bounded by K.
BUFFER_ORDERS = ("refresh_first", "use_first")
SQRT3 = math.sqrt(3.0)


@dataclass(frozen=True)
class FptSvdGains:
    K: float = 20.0  # maximal step length in the x space [rad/s² | m/s²]
    Lambda: float = field(default=10.0, metadata={"param": "lambda"})  # Λ of (16) [1/s]
    beta: float = 0.2  # forgetting factor of the α buffer
    epsilon1: float = 0.05  # λ_n limit for small steps
    epsilon2: float = 1e-5  # λ_n limit for large steps
    shape: float = 0.5  # s, shape factor of λ_n [s²/rad]
    model_gain: float = 10.0  # affine model Q = gain·x + offset [kg | kg·m²]
    model_offset: float = 10.0  # [N | N·m]
    rbf_width: float = 4.0  # RBF weights exp(-width·|q - q_ij|²) [1/rad²]
    x_limit: float = 1.0e4  # |x| beyond this: out of the region of convergence
    effort_limit: float = field(default=1.0e5, metadata={"param": None})  # |Q| [N·m | N]
    buffer_order: str = "refresh_first"  # α buffer: 'refresh_first' | 'use_first'
    alpha_max: float = 1.0  # upper bound of the α estimate; 0 = unbounded (the literal α_n)

    def validate(self, prefix: str = "fpt_svd.") -> FptSvdGains:
        for name in ("K", "Lambda", "model_gain", "rbf_width", "x_limit", "effort_limit",
                     "shape", "epsilon2"):
            require_positive(prefix + ("lambda" if name == "Lambda" else name),
                             getattr(self, name))
        require_nonnegative(prefix + "epsilon1", self.epsilon1)
        require_nonnegative(prefix + "alpha_max", self.alpha_max)
        require_choice(prefix + "buffer_order", self.buffer_order, BUFFER_ORDERS)
        if not 0.0 <= self.beta < 1.0:
            raise ParameterError(prefix + "beta", self.beta, "must be in [0, 1)")
        if not math.isfinite(self.model_offset):
            raise ParameterError(prefix + "model_offset", self.model_offset, "must be finite")
        return self


@dataclass(frozen=True)
class FptSvdConfig(LawConfig):  # the estimate serves the SVD grid only
    gains: FptSvdGains = field(default_factory=FptSvdGains)
    grid: tuple = PAPER_GRID


class StepGains(NamedTuple):
    """:func:`fpt_svd_step`'s numbers, from FptSvdGains."""

    K: float  # maximal step length [rad/s² | m/s²]
    P: float  # (16)'s gains from Λ: 3Λ² [1/s²]
    D: float  # 3Λ [1/s]
    half_i: float  # Λ³ / 2 [1/s³]
    epsilon1: float  # λ_n's limit for small steps
    epsilon2: float  # λ_n's limit for large steps
    shape: float  # λ_n's shape factor [s²/rad]
    alpha_max: float  # α's bound (0: the literal α)
    beta: float  # the α buffer's forgetting factor
    refresh_first: bool  # the buffer's order (docs/decisions.md)
    x_limit: float  # |x| beyond which the iteration restarts
    model_gain: float  # the affine model Q = gain·x + offset
    model_offset: float
    effort_limit: float  # the command's clip [N | N·m]


class FptSvdResult(NamedTuple):
    """What :func:`fpt_svd_step` answers besides the next state."""

    effort: tuple  # Q_n [N·m | N]
    qn: tuple  # q^N(t_n) [rad | m]
    qdn: tuple  # q̇^N(t_n) [rad/s | m/s]
    target: tuple  # q̈^d*_n, the deformed desired acceleration [rad/s² | m/s²]
    alpha: float  # the α used
    alpha_raw: float  # the α estimate before the bound
    lambda_n: float  # the regulating factor λ_n
    k_n: float  # K_n
    xi: float  # ξ_n = ‖q̈^d_n - q̈_r‖ [rad/s² | m/s²]
    out: bool  # out of the region of convergence: restarted from q̈^d


class FptSvd:
    name = "fpt_svd"

    def __init__(self, config: FptSvdConfig):
        self.config = config.validate()
        gains = config.gains
        self.svd = SvdGrid(config.estimate, gains.model_gain, config.grid, gains.rbf_width)
        rate = gains.Lambda
        self.P, self.I, self.D = 3 * rate**2, rate**3, 3 * rate  # (16): (Λ + d/dt)³
        self._gains = StepGains(float(gains.K), float(self.P), float(self.D),
                                float(0.5 * self.I), float(gains.epsilon1),
                                float(gains.epsilon2), float(gains.shape),
                                float(gains.alpha_max), float(gains.beta),
                                gains.buffer_order == "refresh_first", float(gains.x_limit),
                                float(gains.model_gain), float(gains.model_offset),
                                float(gains.effort_limit))
        self.reset(0.0, None, None)
        # compiled (or loaded from the cache) now, not at a first state
        fpt_svd_answer(0.0, 0.001, ZERO3, ZERO3, config.trajectory.kernel_args, self._gains,
                       *self.svd.kernel_args, self.state._replace(has_prev=True), ZERO3, True)
        iteration.input_for(ZERO3, gains)  # a switch's seed

    def loop_args(self) -> tuple:
        """The compiled loop's arguments for this law (pkg_controllers.compiled_loop):
        (trajectory, gains, the SVD grid's nodes, width and table)."""
        return (self.config.trajectory.kernel_args, self._gains, *self.svd.kernel_args)

    def reset(self, t: float, q, qd) -> None:
        self.state: IterationState = iteration.iteration_start()
        self.applied = None  # the drive the plant applied, heard before the next update
        self.out_of_region_count = 0

    def seed(self, effort, previous_qd, previous_law=None) -> None:
        """Taking over from another law (bumpless switch): :func:`iteration.seeded`."""
        self.state = iteration.seeded(self.state, effort, previous_qd, self.config.gains)

    def observe_applied(self, effort) -> None:
        """The drive that acted over the last period (the state's effort), which the next
        update hears first (:func:`iteration.observed`); see the module doc."""
        self.applied = (float(effort[0]), float(effort[1]), float(effort[2]))

    def update(self, t: float, dt: float, q, qd) -> LawOutput:
        applied, self.applied = self.applied, None
        raw, state = fpt_svd_answer(float(t), float(dt), q, qd,
                                    self.config.trajectory.kernel_args, self._gains,
                                    *self.svd.kernel_args, self.state, applied or ZERO3,
                                    applied is not None)
        r, self.state = FptSvdResult._make(raw), IterationState._make(state)
        self.out_of_region_count += r.out
        x = self.state.x
        internals = {"alpha": r.alpha, "alpha_raw": r.alpha_raw, "lambda": r.lambda_n,
                     "K_n": r.k_n, "xi": r.xi, "deformed_1": x[0], "deformed_2": x[1],
                     "deformed_3": x[2], "out_of_region": float(r.out)}
        return LawOutput(r.effort, r.qn, r.qdn, r.target, internals)


@compiled
def fpt_svd_step(t, dt, q, qd, trajectory, gains, nodes, width, by_q1, state, applied,
                 observe: bool):
    """One step of the module doc's iteration: (:class:`FptSvdResult`, the next
    :class:`IterationState`). ``gains``: a :class:`StepGains`; with ``observe``, the drive
    ``applied`` over the last period is heard first (``observe_applied``)."""
    (K, P, D, half_i, eps1, eps2, shape, alpha_max, beta, refresh_first, x_limit, gain,
     offset, limit) = gains
    if observe:
        state = iteration.observed(state, applied, gain, offset)
    step_index, integral, has_prev, prev_qd = state.step_index, state.integral, \
        state.has_prev, state.prev_qd
    x_prev, has_buffer, buffer = state.x, state.has_buffer, state.buffer
    (n1, n2, n3), qdn, (a1, a2, a3) = sample_kernel(t, trajectory[0], trajectory[1],
                                                    trajectory[2], trajectory[3])
    e1, e2, e3 = q[0] - n1, q[1] - n2, q[2] - n3
    i1, i2, i3 = integral
    desired = (a1 - D * (qd[0] - qdn[0]) - P * e1 - half_i * i1,  # (16)
               a2 - D * (qd[1] - qdn[1]) - P * e2 - half_i * i2,
               a3 - D * (qd[2] - qdn[2]) - P * e3 - half_i * i3)
    integral = (i1 + dt * e1, i2 + dt * e2, i3 + dt * e3)
    k_n = K * (0.6 + 0.4 * 100.0 / (step_index + 100.0))
    alpha_raw = alpha = xi = math.nan
    lambda_n = 1.0
    if not has_prev:  # no response observed yet: start from the desired value
        x, target = desired, desired
    else:
        p = prev_qd
        r1, r2, r3 = (qd[0] - p[0]) / dt, (qd[1] - p[1]) / dt, (qd[2] - p[2]) / dt
        g1, g2, g3 = desired[0] - r1, desired[1] - r2, desired[2] - r3
        xi = math.sqrt(g1 * g1 + g2 * g2 + g3 * g3)
        lambda_n = (1 + eps1) + (eps2 - 1 - eps1) * shape * xi / (1 + shape * xi)
        target = (r1 + lambda_n * g1, r2 + lambda_n * g2, r3 + lambda_n * g3)  # q̈^d*
        d1, d2, d3 = lambda_n * g1, lambda_n * g2, lambda_n * g3  # q̈^d* - q̈_r
        f = blend_kernel(q[0], q[1], nodes, width, by_q1)
        u11, u12, u13, u21, u22, u23, u31, u32, u33 = f[0], f[1], f[2], f[3], f[4], f[5], \
            f[6], f[7], f[8]
        s1, s2, s3 = f[9], f[10], f[11]
        v11, v12, v13, v21, v22, v23, v31, v32, v33 = f[12], f[13], f[14], f[15], f[16], \
            f[17], f[18], f[19], f[20]
        c1 = u11 * d1 + u21 * d2 + u31 * d3  # c_l = u^(l)ᵀ (q̈^d* - q̈_r), (9)
        c2 = u12 * d1 + u22 * d2 + u32 * d3
        c3 = u13 * d1 + u23 * d2 + u33 * d3
        cmax = max(abs(c1), abs(c2), abs(c3))
        alpha_raw = k_n * min(s1, s2, s3) / (SQRT3 * cmax) if cmax > 0 else 0.0
        estimate = alpha_raw  # bounded before the forgetting buffer
        if 0 < alpha_max < alpha_raw:
            estimate = alpha_max
        if not has_buffer:
            buffer = estimate / (1 - beta)
        if refresh_first:
            buffer = beta * buffer + estimate
            alpha = (1 - beta) * buffer
        else:
            alpha = (1 - beta) * buffer
            buffer = beta * buffer + estimate
        w1, w2, w3 = alpha * c1 / s1, alpha * c2 / s2, alpha * c3 / s3  # (8)
        x0, x1, x2 = x_prev
        x = (x0 + v11 * w1 + v12 * w2 + v13 * w3, x1 + v21 * w1 + v22 * w2 + v23 * w3,
             x2 + v31 * w1 + v32 * w2 + v33 * w3)
    out = not (math.isfinite(x[0]) and math.isfinite(x[1]) and math.isfinite(x[2])) \
        or max(abs(x[0]), abs(x[1]), abs(x[2])) > x_limit
    if out:
        x = desired  # restart the iteration from the prescription
    effort = (gain * x[0] + offset, gain * x[1] + offset, gain * x[2] + offset)
    if max(abs(effort[0]), abs(effort[1]), abs(effort[2])) > limit:
        out = True
        effort = (min(limit, max(-limit, effort[0])), min(limit, max(-limit, effort[1])),
                  min(limit, max(-limit, effort[2])))
    return (FptSvdResult(effort, (n1, n2, n3), qdn, target, alpha, alpha_raw, lambda_n, k_n,
                         xi, out),
            iteration.stepped(state, integral, (qd[0], qd[1], qd[2]), x, effort, buffer))


class FptSvdLaw(FptSvd):
    """The law registered as ``fpt_svd`` (entry point contract, pkg_controllers.laws); its
    |Q| limit is the controller's ``effort_limit``."""

    Config = FptSvdGains

    def __init__(self, config: FptSvdGains, estimate: PlantParams,
                 trajectory: NominalTrajectory, effort_limit: float | None = None):
        if effort_limit is not None and effort_limit != config.effort_limit:
            config = replace(config, effort_limit=effort_limit)
        super().__init__(FptSvdConfig(estimate, config, trajectory))


@compiled
def fpt_svd_answer(t, dt, q, qd, trajectory, gains, nodes, width, by_q1, state, applied,
                   observe: bool):
    """:func:`fpt_svd_step` for a Python caller (the class, so a node): its FptSvdResult and
    IterationState as plain tuples in their fields' order (``[:]``), which the caller names
    again with ``_make``: numba's boxing of a NamedTuple costs more than Python's
    (docs/decisions.md, "Names at the boundary")."""
    r, next_state = fpt_svd_step(t, dt, q, qd, trajectory, gains, nodes, width, by_q1, state,
                                 applied, observe)
    return r[:], next_state[:]
