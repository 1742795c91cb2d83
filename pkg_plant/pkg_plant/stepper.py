"""The pure plant stepper: explicit Euler at dt with every derivative taken at t_n.

    q_{n+1}  = q_n  + dt q̇_n
    q̇_{n+1}  = q̇_n  + dt H(q_n)⁻¹ (Q_n + Q^dist_n - F_n - h(q_n, q̇_n))         (2), (10)
    z_{n+1}  = z_n  + dt ż_n,  ż_n and F_n from eq (12) at v = q̇_n

The state is explicit and immutable; ``step`` returns the next one (as Gymnasium's functional
environments do). No rclpy here.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from pkg_common.validation import require_vector

from . import model
from .friction import bristle_rate, friction_force
from .params import PlantConfig

ZERO3 = (0.0, 0.0, 0.0)


class PlantState(NamedTuple):  # built every step: a NamedTuple, not a frozen dataclass
    """State of the plant at one instant, in the joint order of ``JOINT_NAMES``."""

    q: tuple[float, float, float]  # positions [rad, rad, m]
    qd: tuple[float, float, float]  # velocities [rad/s, rad/s, m/s]
    bristle_state: tuple[float, float, float] = ZERO3  # LuGre z per axle [rad, rad, m]

    @staticmethod
    def make(q, qd=ZERO3, bristle_state=ZERO3) -> PlantState:
        return PlantState(
            require_vector("initial_state.q", q),
            require_vector("initial_state.qd", qd),
            require_vector("initial_state.z", bristle_state),
        )

    def as_array(self) -> np.ndarray:
        """[q, q̇, z] as a (3, 3) array."""
        return np.array([self.q, self.qd, self.bristle_state])


class StepResult(NamedTuple):  # built every step: a NamedTuple, not a frozen dataclass
    state: PlantState  # the state at t_{n+1}
    friction: tuple[float, float, float]  # F_n, the LuGre forces that acted over the step
    acceleration: tuple[float, float, float]  # q̈_n


class PlantStepper:
    """Advances a :class:`PlantState` by one explicit Euler step."""

    def __init__(self, config: PlantConfig):
        self.config = config.validate()
        self._axles = self.config.friction if self.config.friction_enabled else None

    def friction_at(self, state: PlantState):
        """(F_n, ż_n) per axle at the state; zeros when friction is disabled."""
        if self._axles is None:
            return ZERO3, ZERO3
        (v1, v2, v3), (z1, z2, z3), (a1, a2, a3) = state.qd, state.bristle_state, self._axles
        r1, r2, r3 = bristle_rate(v1, z1, a1), bristle_rate(v2, z2, a2), bristle_rate(v3, z3, a3)
        return (friction_force(v1, z1, r1, a1), friction_force(v2, z2, r2, a2),
                friction_force(v3, z3, r3, a3)), (r1, r2, r3)

    def step(self, state: PlantState, drive, disturbance, dt: float) -> StepResult:
        """One step of length ``dt`` [s] under the drive forces Q_n and disturbance Q^dist_n."""
        forces, rates = self.friction_at(state)
        total = (
            drive[0] + disturbance[0] - forces[0],
            drive[1] + disturbance[1] - forces[1],
            drive[2] + disturbance[2] - forces[2],
        )
        q, qd, z = state.q, state.qd, state.bristle_state
        qdd = model.forward_dynamics(q, qd, total, self.config.params, self.config.model)
        nxt = PlantState(
            (q[0] + dt * qd[0], q[1] + dt * qd[1], q[2] + dt * qd[2]),
            (qd[0] + dt * qdd[0], qd[1] + dt * qdd[1], qd[2] + dt * qdd[2]),
            (z[0] + dt * rates[0], z[1] + dt * rates[1], z[2] + dt * rates[2]),
        )
        return StepResult(nxt, forces, qdd)


def saturate(drive, limit: float) -> tuple[tuple[float, float, float], bool]:
    """The drive clipped to ±limit per axle, and whether it had to be clipped."""
    a, b, c = float(drive[0]), float(drive[1]), float(drive[2])
    if -limit <= a <= limit and -limit <= b <= limit and -limit <= c <= limit:
        return (a, b, c), False  # the usual case, without building a second tuple
    return (min(limit, max(-limit, a)), min(limit, max(-limit, b)),
            min(limit, max(-limit, c))), True
