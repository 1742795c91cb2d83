"""The explicit Euler stepper against closed forms and the mirror symmetry of the system."""

import math

import numpy as np
import pytest
from pkg_plant.params import PlantConfig
from pkg_plant.stepper import PlantState, PlantStepper


@pytest.mark.parametrize("variant", ["paper", "lagrangian"])
def test_uniformly_accelerated_cart_matches_euler_closed_form(variant):
    """At q1 = q2 = 0 with gravity held, a constant cart force F gives q̈3 = F / (M+m1+m2);
    explicit Euler from rest then gives q3_n = a dt² n (n - 1) / 2 exactly (up to rounding)."""
    stepper = PlantStepper(PlantConfig(model=variant))
    p = stepper.config.params
    hold = (-p.m1 * p.g * p.L1, -p.m2 * p.g * p.L2, 30.0)
    state = PlantState.make((0.0, 0.0, 0.0))
    dt, n = 1e-3, 1000
    for _ in range(n):
        state = stepper.step(state, hold, (0, 0, 0), dt).state
    a = 30.0 / (p.M + p.m1 + p.m2)
    assert state.q[2] == pytest.approx(a * dt * dt * n * (n - 1) / 2, rel=1e-9)
    assert state.qd[2] == pytest.approx(a * dt * n, rel=1e-9)
    assert state.q[:2] == (0.0, 0.0)


def test_disturbance_adds_to_drive_and_friction_opposes():
    stepper = PlantStepper(PlantConfig(friction_enabled=True))
    s = PlantState((0.3, -0.2, 0.1), (0.4, -0.5, 0.3), (0.01, -0.02, 0.03))
    a = stepper.step(s, (10.0, 20.0, 30.0), (1.0, 2.0, 3.0), 1e-3)
    b = stepper.step(s, (11.0, 22.0, 33.0), (0.0, 0.0, 0.0), 1e-3)
    assert a.state == b.state
    assert all(f * v > 0 for f, v in zip(a.friction, s.qd))  # opposes the motion here


@pytest.mark.parametrize("friction", [False, True])
def test_mirror_symmetry(friction):
    """Reflecting the world in a vertical plane maps (q1, q2, q3) -> (π-q1, π-q2, -q3) and
    every generalized force to its negative; trajectories map onto each other."""
    stepper = PlantStepper(PlantConfig(model="paper", friction_enabled=friction))
    rng = np.random.default_rng(5)
    s = PlantState((0.6, -0.4, 0.2), (0.3, 0.1, -0.2))
    m = PlantState((math.pi - 0.6, math.pi + 0.4, -0.2), (-0.3, -0.1, 0.2))
    for _ in range(2000):
        force = tuple(rng.normal(scale=50, size=3))
        s = stepper.step(s, force, (0, 0, 0), 1e-3).state
        m = stepper.step(m, tuple(-f for f in force), (0, 0, 0), 1e-3).state
    np.testing.assert_allclose([math.pi - m.q[0], math.pi - m.q[1], -m.q[2]], s.q, atol=1e-9)
    np.testing.assert_allclose([-v for v in m.qd], s.qd, atol=1e-9)
    np.testing.assert_allclose([-z for z in m.bristle_state], s.bristle_state, atol=1e-9)
