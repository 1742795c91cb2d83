"""LuGre friction of one axle, eq (12) (Canudas de Wit et al. 1995, as printed in the paper).

    dz/dt = v - σ0 |v| z / g(v)
    F     = σ0 z + σ1 dz/dt + F_v v

with one of two level functions (``LuGreParams.level``), both g(0) = F_C + F_S:

    'paper'    g(v) = F_C + F_S exp(-|v|/v_s)        eq (12) as the paper prints it
    'canudas'  g(v) = F_C + F_S exp(-(v/v_s)²)       Canudas de Wit et al. 1995, eq (3), whose
                                                    F_S is our F_C + F_S (the static level)

so ``stiction`` is the excess of the static level over the Coulomb level in both. F opposes
the drive: the plant applies Q + Q_disturbance - F.
"""

from __future__ import annotations

import math

from pkg_common.jit import compiled

from .params import LuGreParams


@compiled(inline=True)
def force_of(axle, velocity: float, bristle_state: float, bristle_velocity: float) -> float:
    """F of eq (12); ``axle``: a LuGreValues (LuGreParams.values)."""
    return axle.sigma0 * bristle_state + axle.sigma1 * bristle_velocity + axle.viscous * velocity


@compiled(inline=True)
def lugre(velocity: float, bristle_state: float, axle) -> tuple:
    """(F, dz/dt) of eq (12) for one axle."""
    sigma0, coulomb, stiction = axle.sigma0, axle.coulomb, axle.stiction
    stribeck_velocity = axle.stribeck_velocity
    speed = abs(velocity)
    if axle.gaussian > 0.0:  # 'canudas': Canudas de Wit et al.'s Gaussian Stribeck curve
        ratio = velocity / stribeck_velocity
        level = coulomb + stiction * math.exp(-ratio * ratio)
    else:  # 'paper': eq (12) as printed
        level = coulomb + stiction * math.exp(-speed / stribeck_velocity)
    rate = velocity - sigma0 * speed * bristle_state / level
    return force_of(axle, velocity, bristle_state, rate), rate


def level(velocity: float, p: LuGreParams) -> float:
    """g(v), the friction level of the Stribeck curve (the steady-state |F| without F_v v)."""
    speed = abs(float(velocity))
    if p.level == "canudas":
        return p.coulomb + p.stiction * math.exp(-(speed / p.stribeck_velocity) ** 2)
    return p.coulomb + p.stiction * math.exp(-speed / p.stribeck_velocity)


def bristle_rate(velocity: float, bristle_state: float, p: LuGreParams) -> float:
    """dz/dt of eq (12)."""
    return lugre(float(velocity), float(bristle_state), p.values)[1]


def friction_force(
    velocity: float, bristle_state: float, bristle_velocity: float, p: LuGreParams
) -> float:
    """F of eq (12)."""
    return force_of(p.values, float(velocity), float(bristle_state), float(bristle_velocity))
