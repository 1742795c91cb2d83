"""LuGre, eq (12): steady sliding, stiction at rest, bounded bristles."""

import math

import numpy as np
import pytest
from pkg_plant.friction import bristle_rate, friction_force
from pkg_plant.params import PAPER_FRICTION


def settle(velocity, p):
    """Integrate z at constant v for 25 time constants τ = (F_C + F_S e^(-|v|/v_s)) / (σ0 |v|);
    with the paper's soft bristles τ is minutes at low speed."""
    tau = (p.coulomb + p.stiction * math.exp(-abs(velocity) / p.stribeck_velocity)) / (
        p.sigma0 * abs(velocity))
    dt = tau / 400
    z = 0.0
    for _ in range(25 * 400):
        z += dt * bristle_rate(velocity, z, p)
    return z


@pytest.mark.parametrize("axle", range(3))
@pytest.mark.parametrize("velocity", [-2.0, -0.3, -0.05, 0.02, 0.1, 1.5])
def test_steady_sliding_force(axle, velocity):
    p = PAPER_FRICTION[axle]
    z = settle(velocity, p)
    force = friction_force(velocity, z, bristle_rate(velocity, z, p), p)
    expected = math.copysign(p.coulomb + p.stiction * math.exp(-abs(velocity) /
                                                               p.stribeck_velocity), velocity)
    expected += p.viscous * velocity
    assert force == pytest.approx(expected, rel=1e-6)


def test_stiction_force_remains_at_zero_velocity():
    p = PAPER_FRICTION[0]
    z = 0.0
    for _ in range(2000):  # pre-sliding: 2 s at 0.5 rad/s
        z += 1e-3 * bristle_rate(0.5, z, p)
    assert bristle_rate(0.0, z, p) == 0.0  # dz/dt = 0 for v = 0
    force = friction_force(0.0, z, 0.0, p)
    assert math.isfinite(force) and force == pytest.approx(p.sigma0 * z) and force > 1.0


def test_bristle_state_stays_bounded():
    rng = np.random.default_rng(3)
    for p in PAPER_FRICTION:
        bound = (p.coulomb + p.stiction) / p.sigma0
        z = 0.0
        for v in rng.normal(scale=3.0, size=20000):
            z += 1e-3 * bristle_rate(v, z, p)
            assert abs(z) <= bound * (1 + 1e-9)

