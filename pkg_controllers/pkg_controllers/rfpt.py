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

from pkg_common.validation import ParameterError, require_positive
from pkg_plant.params import PlantParams

from .fpt_svd import input_for
from .law import LawOutput
from .trajectory import NominalTrajectory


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
    norm = math.sqrt(sum(v * v for v in h))
    if norm < gains.h_min:
        return tuple(x)
    factor = gains.B * math.tanh(gains.A * norm)
    return tuple((1.0 + factor) * xi + factor * gains.K * hi / norm for xi, hi in zip(x, h))


class Rfpt:
    name = "rfpt"
    Config = RfptGains

    def __init__(self, config: RfptGains, estimate: PlantParams, trajectory: NominalTrajectory,
                 effort_limit: float = 1.0e5):
        self.gains, self.trajectory = config.validate(), trajectory.validate()
        self.effort_limit = effort_limit
        rate = config.Lambda
        self.P, self.I, self.D = 3 * rate**2, rate**3, 3 * rate  # (16)
        self.reset(0.0, None, None)

    def reset(self, t: float, q, qd) -> None:
        self.integral = (0.0, 0.0, 0.0)
        self.prev_qd = None
        self.x = None
        self.last_effort = None

    def seed(self, effort, previous_qd, previous_law=None) -> None:
        """Taking over from another law: as FPT/SVD, continue from the last command's x."""
        self.x = input_for(effort, self.gains)
        self.last_effort = tuple(effort)
        self.prev_qd = tuple(previous_qd) if previous_qd is not None else None

    def observe_applied(self, effort) -> None:
        """As FPT/SVD: a held or clipped drive sets x to what the affine model maps it to."""
        if self.x is not None and tuple(effort) != self.last_effort:
            self.x = input_for(effort, self.gains)

    def update(self, t: float, dt: float, q, qd) -> LawOutput:
        g = self.gains
        qn, qdn, qddn = self.trajectory.sample(t)
        e = [q[i] - qn[i] for i in range(3)]
        desired = tuple(qddn[i] - self.D * (qd[i] - qdn[i]) - self.P * e[i]
                        - 0.5 * self.I * self.integral[i] for i in range(3))  # (16)
        self.integral = tuple(self.integral[i] + dt * e[i] for i in range(3))
        h_norm = math.nan
        if self.prev_qd is None or self.x is None:
            x = desired
        else:
            response = tuple((qd[i] - self.prev_qd[i]) / dt for i in range(3))  # f(x_{n-1})
            h = tuple(response[i] - desired[i] for i in range(3))
            h_norm = math.sqrt(sum(v * v for v in h))
            x = rfpt_step(self.x, h, g)
        self.prev_qd = tuple(qd)
        out = not all(map(math.isfinite, x)) or max(map(abs, x)) > g.x_limit
        if out:
            x = desired
        self.x = x
        effort = tuple(g.model_gain * v + g.model_offset for v in x)
        limit = self.effort_limit
        if max(map(abs, effort)) > limit:
            out = True
            effort = tuple(min(limit, max(-limit, f)) for f in effort)
        self.last_effort = effort
        internals = {"h_norm": h_norm, "sigma": math.tanh(g.A * h_norm) if h_norm == h_norm
                     else math.nan, "deformed_1": x[0], "deformed_2": x[1],
                     "deformed_3": x[2], "out_of_region": float(out)}
        return LawOutput(effort, qn, qdn, desired, internals)
