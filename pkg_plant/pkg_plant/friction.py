"""LuGre friction of one axle, eq (12) (Canudas de Wit et al. 1995, as printed in the paper).

    dz/dt = v - σ0 |v| z / (F_C + F_S exp(-|v|/v_s))
    F     = σ0 z + σ1 dz/dt + F_v v

F opposes the drive: the plant applies Q + Q_disturbance - F.
"""

from __future__ import annotations

import math

from pkg_common.jit import compiled

from .params import LuGreParams


@compiled
def force_of(axle, velocity: float, bristle_state: float, bristle_velocity: float) -> float:
    """F of eq (12); ``axle`` = LuGreParams.values (sigma0, sigma1, viscous, coulomb,
    stiction, stribeck_velocity)."""
    return axle[0] * bristle_state + axle[1] * bristle_velocity + axle[2] * velocity


@compiled
def lugre(velocity: float, bristle_state: float, axle) -> tuple:
    """(F, dz/dt) of eq (12) for one axle."""
    sigma0, coulomb, stiction, stribeck_velocity = axle[0], axle[3], axle[4], axle[5]
    speed = abs(velocity)
    level = coulomb + stiction * math.exp(-speed / stribeck_velocity)
    rate = velocity - sigma0 * speed * bristle_state / level
    return force_of(axle, velocity, bristle_state, rate), rate


def bristle_rate(velocity: float, bristle_state: float, p: LuGreParams) -> float:
    """dz/dt of eq (12)."""
    return lugre(float(velocity), float(bristle_state), p.values)[1]


def friction_force(
    velocity: float, bristle_state: float, bristle_velocity: float, p: LuGreParams
) -> float:
    """F of eq (12)."""
    return force_of(p.values, float(velocity), float(bristle_state), float(bristle_velocity))
