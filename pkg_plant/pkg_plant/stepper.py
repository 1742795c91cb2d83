"""The pure plant stepper: explicit Euler at dt with every derivative taken at t_n.

    q_{n+1}  = q_n  + dt q̇_n
    q̇_{n+1}  = q̇_n  + dt H(q_n)⁻¹ (Q_n + Q^dist_n - F_n - h(q_n, q̇_n))         (2), (10)
    z_{n+1}  = z_n  + dt ż_n,  ż_n and F_n from eq (12) at v = q̇_n

With ``substeps`` = s > 1 the step dt is s explicit Euler steps of dt/s under the same drive
and disturbance (stiff friction: docs/decisions.md); F_n and q̈_n are then the means over the
s steps, F_n = Σ F / s and q̈_n = Σ q̈ / s = (q̇_{n+1} - q̇_n) / dt. The state is explicit
and immutable; ``step`` returns the next one (as Gymnasium's functional environments do).
No rclpy here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from pkg_common.jit import compiled
from pkg_common.validation import require_vector

from . import model
from .friction import lugre
from .model import forward_dynamics_kernel
from .params import LuGreValues, PlantConfig, PlantProducts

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


@compiled(inline=True)
def euler_step(q, qd, z, drive, disturbance, dt: float, k, paper: bool, friction_on: bool,
               axle1, axle2, axle3, substeps: int) -> tuple:
    """One step dt: (q, q̇, z at t_{n+1}, F_n, q̈_n), ``substeps`` explicit Euler steps of
    dt / substeps. ``k``: the plant's products, ``axle1..3``: LuGreParams.values (ignored
    unless ``friction_on``)."""
    if substeps == 1:
        return euler_substep(q, qd, z, drive, disturbance, dt, k, paper, friction_on,
                             axle1, axle2, axle3)
    h = dt / substeps
    f1 = f2 = f3 = a1 = a2 = a3 = 0.0
    position, velocity, bristles = (q[0], q[1], q[2]), (qd[0], qd[1], qd[2]), (z[0], z[1], z[2])
    for _ in range(substeps):
        position, velocity, bristles, f, a = euler_substep(
            position, velocity, bristles, drive, disturbance, h, k, paper, friction_on, axle1,
            axle2, axle3)
        f1, f2, f3 = f1 + f[0], f2 + f[1], f3 + f[2]
        a1, a2, a3 = a1 + a[0], a2 + a[1], a3 + a[2]
    return position, velocity, bristles, (f1 / substeps, f2 / substeps, f3 / substeps), \
        (a1 / substeps, a2 / substeps, a3 / substeps)


@compiled
def euler_substep(q, qd, z, drive, disturbance, dt: float, k, paper: bool, friction_on: bool,
                  axle1, axle2, axle3) -> tuple:
    """One explicit Euler step of length ``dt``: (q, q̇, z at t + dt, F, q̈), eqs (2), (12)."""
    if friction_on:
        f1, r1 = lugre(qd[0], z[0], axle1)
        f2, r2 = lugre(qd[1], z[1], axle2)
        f3, r3 = lugre(qd[2], z[2], axle3)
    else:
        f1 = f2 = f3 = r1 = r2 = r3 = 0.0
    total = (drive[0] + disturbance[0] - f1, drive[1] + disturbance[1] - f2,
             drive[2] + disturbance[2] - f3)
    qdd = forward_dynamics_kernel(q, qd, total, k, paper)
    return ((q[0] + dt * qd[0], q[1] + dt * qd[1], q[2] + dt * qd[2]),
            (qd[0] + dt * qdd[0], qd[1] + dt * qdd[1], qd[2] + dt * qdd[2]),
            (z[0] + dt * r1, z[1] + dt * r2, z[2] + dt * r3), (f1, f2, f3), qdd)


class StepperArgs(NamedTuple):
    """:func:`euler_step`'s arguments after dt, from a PlantConfig."""

    products: PlantProducts  # eq (10)'s parameter products
    paper: bool  # eq (10) as printed (else the Lagrangian's)
    friction_on: bool
    axle1: LuGreValues  # pendulum_1's LuGre (12)
    axle2: LuGreValues  # pendulum_2's
    axle3: LuGreValues  # the cart's
    substeps: int  # explicit Euler steps a step


class PlantStepper:
    """Advances a :class:`PlantState` by one explicit Euler step (:func:`euler_step`)."""

    def __init__(self, config: PlantConfig):
        self.config = config.validate()
        axles = tuple(a.values for a in self.config.friction)
        self.kernel_args = StepperArgs(self.config.params.products,
                                       model.is_paper(self.config.model),
                                       bool(self.config.friction_enabled), *axles,
                                       int(self.config.substeps))
        # compiled (or loaded from the cache) now, not at the first step of a realtime loop
        euler_step(ZERO3, ZERO3, ZERO3, ZERO3, ZERO3, 0.0, *self.kernel_args)
        clip_kernel(0.0, 0.0, 0.0, 1.0)

    def friction_at(self, state: PlantState):
        """(F_n, ż_n) per axle at the state; zeros when friction is disabled."""
        args = self.kernel_args
        if not args.friction_on:
            return ZERO3, ZERO3
        pairs = [lugre(v, z, axle) for v, z, axle in zip(state.qd, state.bristle_state,
                                                         (args.axle1, args.axle2, args.axle3))]
        return tuple(f for f, _ in pairs), tuple(r for _, r in pairs)

    def step(self, state: PlantState, drive, disturbance, dt: float) -> StepResult:
        """One step of length ``dt`` [s] under the drive forces Q_n and disturbance Q^dist_n."""
        q, qd, z, forces, qdd = euler_step(state.q, state.qd, state.bristle_state,
                                           (float(drive[0]), float(drive[1]), float(drive[2])),
                                           (float(disturbance[0]), float(disturbance[1]),
                                            float(disturbance[2])), dt, *self.kernel_args)
        return StepResult(PlantState(q, qd, z), forces, qdd)


def saturate(drive, limit: float) -> tuple[tuple[float, float, float], bool]:
    """The drive clipped to ±limit per axle, and whether it had to be clipped: the plant's and
    the law runner's saturation (:func:`clip_kernel`)."""
    return clip_kernel(float(drive[0]), float(drive[1]), float(drive[2]), float(limit))


@compiled
def clip_kernel(a: float, b: float, c: float, limit: float):
    """(a, b, c) clipped to ±limit, and whether it had to be clipped."""
    if -limit <= a <= limit and -limit <= b <= limit and -limit <= c <= limit:
        return (a, b, c), False  # the usual case, without building a second tuple
    return (min(limit, max(-limit, a)), min(limit, max(-limit, b)),
            min(limit, max(-limit, c))), True


def limit_steps(drive, limit: float, at_limit: int) -> int:
    """The steps in a row with the drive of some axle at ±limit, this one included: the
    count that ``saturation_limit`` bounds (0 when no axle is at the limit)."""
    a, b, c = drive
    if a >= limit or a <= -limit or b >= limit or b <= -limit or c >= limit or c <= -limit:
        return at_limit + 1
    return 0


def within_bounds(q, qd, z, max_position: float, max_velocity: float) -> bool:
    """The state inside the run's bounds; false for NaN and Inf too (every comparison with
    NaN is false)."""
    return (abs(q[0]) <= max_position and abs(q[1]) <= max_position
            and abs(q[2]) <= max_position and abs(qd[0]) <= max_velocity
            and abs(qd[1]) <= max_velocity and abs(qd[2]) <= max_velocity
            and math.isfinite(z[0]) and math.isfinite(z[1]) and math.isfinite(z[2]))


def through_delay(in_flight, n: int, command):
    """The transport delay of k = len(in_flight) steps: step n acts on the command of step
    n - k (zeros for the first k), and ``command`` takes its place in the (k, 3) array."""
    slot = n % len(in_flight)
    drive = (in_flight[slot, 0], in_flight[slot, 1], in_flight[slot, 2])
    in_flight[slot, 0], in_flight[slot, 1], in_flight[slot, 2] = command
    return drive


# The same rules compiled, for the compiled loop. PlantRun calls the functions above in
# Python: they only compare, so both forms answer alike, and a call through numba's
# dispatcher costs a step-by-step loop 8 % (docs/decisions.md, the compiled core's machinery).
limit_steps_kernel = compiled(inline=True)(limit_steps)
within_bounds_kernel = compiled(inline=True)(within_bounds)
through_delay_kernel = compiled(inline=True)(through_delay)
