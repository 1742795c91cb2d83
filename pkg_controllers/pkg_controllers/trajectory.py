"""The nominal trajectory q^N(t). The paper does not give its own; DESIGN fixes this one:

    q1N = 0.6 + 0.5 sin(1.3 t) rad,  q2N = -0.4 + 0.7 sin(0.8 t) rad,  q3N = 0 m
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

from pkg_common.jit import compiled
from pkg_common.validation import ParameterError, require_vector


@dataclass(frozen=True)
class NominalTrajectory:
    """q^N_i(t) = offset_i + amplitude_i sin(omega_i t + phase_i), per joint."""

    offset: tuple[float, float, float] = (0.6, -0.4, 0.0)  # [rad, rad, m]
    amplitude: tuple[float, float, float] = (0.5, 0.7, 0.0)  # [rad, rad, m]
    omega: tuple[float, float, float] = (1.3, 0.8, 0.0)  # angular frequency [rad/s]
    phase: tuple[float, float, float] = (0.0, 0.0, 0.0)  # [rad]

    def validate(self, prefix: str = "trajectory.") -> NominalTrajectory:
        for name in ("offset", "amplitude", "omega", "phase"):
            require_vector(prefix + name, getattr(self, name))
        if any(w < 0 for w in self.omega):
            raise ParameterError(prefix + "omega", self.omega, "frequencies must be >= 0")
        return self

    @cached_property
    def kernel_args(self) -> tuple:
        """(offset, amplitude, omega, phase) as tuples of floats: :func:`sample_kernel`'s."""
        return tuple(tuple(float(v) for v in getattr(self, name))
                     for name in ("offset", "amplitude", "omega", "phase"))

    def sample(self, t: float):
        """(q^N, q̇^N, q̈^N) at time t [s], each a tuple of three floats."""
        return sample_kernel(float(t), *self.kernel_args)


@compiled
def sample_kernel(t: float, offset, amplitude, omega, phase):
    """(q^N, q̇^N, q̈^N) at t of q^N_i = offset_i + amplitude_i sin(omega_i t + phase_i)."""
    (c1, c2, c3), (a1, a2, a3) = offset, amplitude
    (w1, w2, w3), (p1, p2, p3) = omega, phase
    s1, s2, s3 = math.sin(w1 * t + p1), math.sin(w2 * t + p2), math.sin(w3 * t + p3)
    k1, k2, k3 = math.cos(w1 * t + p1), math.cos(w2 * t + p2), math.cos(w3 * t + p3)
    return ((c1 + a1 * s1, c2 + a2 * s2, c3 + a3 * s3),
            (a1 * w1 * k1, a2 * w2 * k2, a3 * w3 * k3),
            (-a1 * w1 * w1 * s1, -a2 * w2 * w2 * s2, -a3 * w3 * w3 * s3))
