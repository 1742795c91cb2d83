"""LuGre friction of one axle, eq (12) (Canudas de Wit et al. 1995, as printed in the paper).

    dz/dt = v - σ0 |v| z / (F_C + F_S exp(-|v|/v_s))
    F     = σ0 z + σ1 dz/dt + F_v v

F opposes the drive: the plant applies Q + Q_disturbance - F.
"""

from __future__ import annotations

import math

from .params import LuGreParams


def bristle_rate(velocity: float, bristle_state: float, p: LuGreParams) -> float:
    """dz/dt of eq (12)."""
    speed = abs(velocity)
    level = p.coulomb + p.stiction * math.exp(-speed / p.stribeck_velocity)
    return velocity - p.sigma0 * speed * bristle_state / level


def friction_force(
    velocity: float, bristle_state: float, bristle_velocity: float, p: LuGreParams
) -> float:
    """F of eq (12)."""
    return p.sigma0 * bristle_state + p.sigma1 * bristle_velocity + p.viscous * velocity

