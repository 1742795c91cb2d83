"""Robust Fixed Point Transformation (RFPT) adaptive control: the successor of FPT (Tar,
Bitó, Nádai, Tenreiro Machado, Acta Polytechnica Hungarica 6(1), 2009).

The kinematic block (16) gives the desired acceleration x^d_n, as for FPT/SVD. With the
response f(x_{n-1}) (the realised acceleration, a backward difference of the measured
velocities) and h = f(x_{n-1}) - x^d_n, the deformed input is iterated as

    x_n = (1 + B σ(A‖h‖)) x_{n-1} + B σ(A‖h‖) K h / ‖h‖,   σ = tanh            (RFPT, MIMO)

and held when ‖h‖ is below ``h_min``. The command comes from the same rough affine model as
FPT/SVD: Q_n = model_gain · x_n + model_offset.

Convergence condition relied on. Near the fixed point (h → 0) σ(A‖h‖) ≈ A‖h‖, and with
K ≫ ‖x‖ the map is x ↦ x + B A K h(x), whose Jacobian is I + B A K J with J = ∂f/∂x, the
plant's response to the deformed input: J = model_gain · H(q)⁻¹ of the true plant. With B = -1
the iteration contracts when every eigenvalue λ of J satisfies 0 < A K λ < 2. On this plant
(section 4 masses) λ(10 H⁻¹) lies in [0.23, 2.83] over q1, q2 ∈ [-π, π] and in [0.24, 1.92]
along DESIGN's nominal trajectory, so there A K < 1.04 is needed; A K = 0.5 keeps every mode
of the whole workspace inside the condition. The defaults K = 5000, A = 1e-4 (A K = 0.5),
B = -1 were chosen so; closed-loop runs confirm the bound (A K = 1.0 tracks, 1.5 chatters and
loses the trajectory; test_laws). Like FPT/SVD the law is out of its region when x leaves
``x_limit`` or Q needs clipping: it then restarts from x = x^d. No rclpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from pkg_common.jit import compiled
from pkg_common.validation import ParameterError, require_positive
from pkg_plant.params import PlantParams

from . import iteration
from .iteration import ZERO3, IterationState
from .law import LawOutput
from .trajectory import NominalTrajectory, sample_kernel


@dataclass(frozen=True)
class RfptGains:
    K: float = 5000.0  # the fixed point's scaling; K ≫ |x| [rad/s² | m/s²]
    B: float = -1.0  # ±1, the sign of the correction
    A: float = 1.0e-4  # σ's argument scale [s²/rad]; A·K sets the contraction
    Lambda: float = field(default=10.0, metadata={"param": "lambda"})  # Λ of (16) [1/s]
    h_min: float = 1.0e-9  # ‖h‖ below which x is held [rad/s²]
    model_gain: float = 10.0  # affine model Q = gain·x + offset, as FPT/SVD [kg | kg·m²]
    model_offset: float = 10.0  # [N | N·m]
    x_limit: float = 1.0e4  # |x| beyond this: out of the region of convergence

    def validate(self, prefix: str = "rfpt.") -> RfptGains:
        for name in ("K", "A", "Lambda", "h_min", "model_gain", "x_limit"):
            require_positive(prefix + ("lambda" if name == "Lambda" else name),
                             getattr(self, name))
        if self.B not in (-1.0, 1.0):
            raise ParameterError(prefix + "B", self.B, "must be 1 or -1")
        if not math.isfinite(self.model_offset):
            raise ParameterError(prefix + "model_offset", self.model_offset, "must be finite")
        return self


def rfpt_step(x, h, gains: RfptGains):
    """One RFPT iteration: x_{n+1} from x_n and h = f(x_n) - x^d (sequences of floats)."""
    return tuple(rfpt_iteration(np.array(x, dtype=float), np.array(h, dtype=float), gains.K,
                                gains.B, gains.A, gains.h_min).tolist())


@compiled
def rfpt_iteration(x, h, K: float, B: float, A: float, h_min: float):
    """The module doc's iteration on arrays of any length; x itself below ``h_min``."""
    norm2 = 0.0
    for i in range(h.shape[0]):
        norm2 += h[i] * h[i]
    norm = math.sqrt(norm2)
    if norm < h_min:
        return x.copy()
    factor = B * math.tanh(A * norm)
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        out[i] = (1.0 + factor) * x[i] + factor * K * h[i] / norm
    return out


class RfptResult(NamedTuple):
    """What :func:`rfpt_terms` answers besides the next state."""

    effort: tuple  # Q_n [N·m | N]
    qn: tuple  # q^N(t_n) [rad | m]
    qdn: tuple  # q̇^N(t_n) [rad/s | m/s]
    desired: tuple  # x^d, (16)'s desired acceleration [rad/s² | m/s²]
    h_norm: float  # ‖h‖ = ‖f(x_{n-1}) - x^d‖ [rad/s² | m/s²]
    sigma: float  # σ = tanh(A ‖h‖)
    out: bool  # out of the region of convergence: restarted from x^d


@compiled
def rfpt_terms(t, dt, q, qd, trajectory, gains, state, applied, observe: bool):
    """One step of :class:`Rfpt`: (:class:`RfptResult`, the next :class:`IterationState`).
    ``gains``: a :class:`RfptStepGains`; ``applied``, ``observe``: as in fpt_svd_step."""
    P, D, half_i, K, B, A, h_min, x_limit, gain, offset, limit = gains
    if observe:
        state = iteration.observed(state, applied, gain, offset)
    integral, has_prev, prev_qd, has_x, x_prev = state.integral, state.has_prev, \
        state.prev_qd, state.has_x, state.x
    qn, qdn, qddn = sample_kernel(t, trajectory[0], trajectory[1], trajectory[2], trajectory[3])
    e1, e2, e3 = q[0] - qn[0], q[1] - qn[1], q[2] - qn[2]
    i1, i2, i3 = integral
    desired = (qddn[0] - D * (qd[0] - qdn[0]) - P * e1 - half_i * i1,  # (16)
               qddn[1] - D * (qd[1] - qdn[1]) - P * e2 - half_i * i2,
               qddn[2] - D * (qd[2] - qdn[2]) - P * e3 - half_i * i3)
    integral = (i1 + dt * e1, i2 + dt * e2, i3 + dt * e3)
    h_norm = math.nan
    x = desired
    if has_prev and has_x:
        h = np.array(((qd[0] - prev_qd[0]) / dt - desired[0],  # f(x_{n-1}) - x^d
                      (qd[1] - prev_qd[1]) / dt - desired[1],
                      (qd[2] - prev_qd[2]) / dt - desired[2]))
        h_norm = math.sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2])
        nxt = rfpt_iteration(np.array(x_prev), h, K, B, A, h_min)
        x = (nxt[0], nxt[1], nxt[2])
    out = not (math.isfinite(x[0]) and math.isfinite(x[1]) and math.isfinite(x[2])) \
        or max(abs(x[0]), abs(x[1]), abs(x[2])) > x_limit
    if out:
        x = desired
    effort = (gain * x[0] + offset, gain * x[1] + offset, gain * x[2] + offset)
    if max(abs(effort[0]), abs(effort[1]), abs(effort[2])) > limit:
        out = True
        effort = (min(limit, max(-limit, effort[0])), min(limit, max(-limit, effort[1])),
                  min(limit, max(-limit, effort[2])))
    sigma = math.tanh(A * h_norm) if h_norm == h_norm else math.nan
    return (RfptResult(effort, qn, qdn, desired, h_norm, sigma, out),
            iteration.stepped(state, integral, (qd[0], qd[1], qd[2]), x, effort, state.buffer))


class RfptStepGains(NamedTuple):
    """:func:`rfpt_terms`'s numbers, from RfptGains."""

    P: float  # (16)'s gains from Λ: 3Λ² [1/s²]
    D: float  # 3Λ [1/s]
    half_i: float  # Λ³ / 2 [1/s³]
    K: float  # the fixed point's scaling [rad/s² | m/s²]
    B: float  # ±1, the sign of the correction
    A: float  # σ's argument scale [s²/rad]
    h_min: float  # ‖h‖ below which x is held [rad/s²]
    x_limit: float  # |x| beyond which it restarts
    model_gain: float  # the affine model Q = gain·x + offset
    model_offset: float
    effort_limit: float  # the command's clip [N | N·m]


class Rfpt:
    name = "rfpt"
    Config = RfptGains

    def __init__(self, config: RfptGains, estimate: PlantParams, trajectory: NominalTrajectory,
                 effort_limit: float = 1.0e5):
        self.gains, self.trajectory = config.validate(), trajectory.validate()
        self.effort_limit = effort_limit
        rate = config.Lambda
        self.P, self.I, self.D = 3 * rate**2, rate**3, 3 * rate  # (16)
        g = config
        self._gains = RfptStepGains(*(float(v) for v in (
            self.P, self.D, 0.5 * self.I, g.K, g.B, g.A, g.h_min, g.x_limit, g.model_gain,
            g.model_offset, effort_limit)))
        self.reset(0.0, None, None)
        # compiled (or loaded from the cache) now, not at a first state
        rfpt_answer(0.0, 0.001, ZERO3, ZERO3, trajectory.kernel_args, self._gains,
                    self.state._replace(has_prev=True, has_x=True), ZERO3, True)
        iteration.input_for(ZERO3, self.gains)  # a switch's seed

    def loop_args(self) -> tuple:
        """The compiled loop's arguments for this law: (trajectory, gains)."""
        return self.trajectory.kernel_args, self._gains

    def reset(self, t: float, q, qd) -> None:
        self.state: IterationState = iteration.iteration_start()
        self.applied = None  # the drive the plant applied, heard before the next update

    def seed(self, effort, previous_qd, previous_law=None) -> None:
        """Taking over from another law: as FPT/SVD, continue from the last command's x."""
        self.state = iteration.seeded(self.state, effort, previous_qd, self.gains)

    def observe_applied(self, effort) -> None:
        """As FPT/SVD: a held or clipped drive sets x to what the affine model maps it to."""
        self.applied = (float(effort[0]), float(effort[1]), float(effort[2]))

    def update(self, t: float, dt: float, q, qd) -> LawOutput:
        applied, self.applied = self.applied, None
        raw, state = rfpt_answer(float(t), float(dt), q, qd, self.trajectory.kernel_args,
                                 self._gains, self.state, applied or ZERO3, applied is not None)
        r, self.state = RfptResult._make(raw), IterationState._make(state)
        x = self.state.x
        internals = {"h_norm": r.h_norm, "sigma": r.sigma, "deformed_1": x[0],
                     "deformed_2": x[1], "deformed_3": x[2], "out_of_region": float(r.out)}
        return LawOutput(r.effort, r.qn, r.qdn, r.desired, internals)


@compiled
def rfpt_answer(t, dt, q, qd, trajectory, gains, state, applied, observe: bool):
    """:func:`rfpt_terms` for a Python caller, as :func:`fpt_svd_answer`: its two
    NamedTuples as plain tuples, named again by the caller."""
    r, next_state = rfpt_terms(t, dt, q, qd, trajectory, gains, state, applied, observe)
    return r[:], next_state[:]
