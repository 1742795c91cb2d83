"""Eq (10)-(11) against independent facts: symmetry, det, energy, skew-symmetry, Lagrange."""

import math

import numpy as np
import pytest
from pkg_plant.params import PlantParams

from pkg_plant import model

P = PlantParams()
RNG = np.random.default_rng(7)


def random_states(n=20):
    return [(RNG.uniform(-4, 4, 3), RNG.uniform(-3, 3, 3)) for _ in range(n)]


def test_inertia_symmetric_positive_definite_and_det_is_eq_11():
    for q, _ in random_states():
        H = model.inertia(q, P)
        assert np.array_equal(H, H.T)
        assert np.all(np.linalg.eigvalsh(H) > 0)
        det11 = P.m1 * P.L1**2 * P.m2 * P.L2**2 * (
            P.M + P.m1 + P.m2 - P.m1 * math.sin(q[0]) ** 2 - P.m2 * math.sin(q[1]) ** 2)
        assert np.linalg.det(H) == pytest.approx(det11, rel=1e-12)
    # eq (11): the minimum m1 L1² m2 L2² M is reached at q1, q2 = ±π/2
    H = model.inertia((math.pi / 2, -math.pi / 2, 0.0), P)
    assert np.linalg.det(H) == pytest.approx(P.m1 * P.L1**2 * P.m2 * P.L2**2 * P.M)


def test_solve_inertia_inverts_H():
    for q, _ in random_states():
        rhs = RNG.normal(size=3)
        x = model.solve_inertia(q, P, rhs)
        np.testing.assert_allclose(model.inertia(q, P) @ x, rhs, atol=1e-12)


def cartesian_lagrangian(q, qd, p=P):
    """L from body positions: cart at x=q3, ball i at (q3 + L_i cos q_i, L_i sin q_i), y down."""
    T = 0.5 * p.M * qd[2] ** 2
    V = 0.0
    for m, L, qi, qdi in ((p.m1, p.L1, q[0], qd[0]), (p.m2, p.L2, q[1], qd[1])):
        vx = qd[2] - L * math.sin(qi) * qdi
        vy = L * math.cos(qi) * qdi
        T += 0.5 * m * (vx * vx + vy * vy)
        V -= m * p.g * L * math.sin(qi)  # y points down: height -y
    return T - V


def euler_lagrange_forces(q, qd, qdd, h=1e-5):
    """Q = d/dt ∂L/∂q̇ - ∂L/∂q by central differences of the Cartesian Lagrangian."""
    q, qd, qdd = map(np.asarray, (q, qd, qdd))

    def dL_dqd(qq, vv, i):
        e = np.eye(3)[i] * h
        return (cartesian_lagrangian(qq, vv + e) - cartesian_lagrangian(qq, vv - e)) / (2 * h)

    Q = np.zeros(3)
    for i in range(3):
        e = np.eye(3)[i] * h
        # d/dt ∂L/∂q̇_i along (q̇, q̈), and ∂L/∂q_i
        ddt = (dL_dqd(q + h * qd, qd + h * qdd, i) - dL_dqd(q - h * qd, qd - h * qdd, i)) / (
            2 * h)
        dq = (cartesian_lagrangian(q + e, qd) - cartesian_lagrangian(q - e, qd)) / (2 * h)
        Q[i] = ddt - dq
    return Q


def test_lagrangian_variant_is_euler_lagrange_of_the_cartesian_system():
    for q, qd in random_states(10):
        qdd = RNG.normal(size=3)
        ours = model.inertia(q, P) @ qdd + np.array(model.bias(q, qd, P, "lagrangian"))
        np.testing.assert_allclose(ours, euler_lagrange_forces(q, qd, qdd), rtol=1e-5,
                                   atol=1e-4)


def test_paper_variant_is_eq_10_as_printed():
    """The paper's rows 1-2 differ from the Euler-Lagrange ones by -m_i L_i cos q_i q̇_i q̇_3."""
    for q, qd in random_states(10):
        extra = np.array(model.bias(q, qd, P, "paper")) - model.bias(q, qd, P, "lagrangian")
        expected = [-P.m1 * P.L1 * math.cos(q[0]) * qd[0] * qd[2],
                    -P.m2 * P.L2 * math.cos(q[1]) * qd[1] * qd[2], 0.0]
        np.testing.assert_allclose(extra, expected, atol=1e-12)


def test_bias_is_C_qd_plus_g():
    for variant in model.MODELS:
        for q, qd in random_states(5):
            h = model.coriolis(q, qd, P, variant) @ qd + model.gravity(q, P)
            np.testing.assert_allclose(model.bias(q, qd, P, variant), h, atol=1e-12)


def hdot_minus_2c(q, qd, variant, h=1e-6):
    Hdot = (model.inertia(q + h * qd, P) - model.inertia(q - h * qd, P)) / (2 * h)
    return Hdot - 2 * model.coriolis(q, qd, P, variant)


def test_hdot_minus_2c_skew_for_lagrangian_not_for_paper():
    worst_paper = 0.0
    for q, qd in random_states():
        N = hdot_minus_2c(q, qd, "lagrangian")
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-7)
        N = hdot_minus_2c(q, qd, "paper")
        worst_paper = max(worst_paper, np.abs(N + N.T).max())
    assert worst_paper > 1.0  # diagonal -m_i L_i cos q_i q̇_3 is not zero


def rk4_energy_drift(variant, duration=5.0, dt=1e-3):
    q, qd = np.array([0.6, -0.4, 0.0]), np.array([0.5, -0.3, 0.2])

    def f(x):
        acc = model.forward_dynamics(x[:3], x[3:], (0.0, 0.0, 0.0), P, variant)
        return np.concatenate([x[3:], acc])

    x = np.concatenate([q, qd])
    e0 = model.energy(x[:3], x[3:], P)
    drift = 0.0
    for _ in range(round(duration / dt)):
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        drift = max(drift, abs(model.energy(x[:3], x[3:], P) - e0))
    scale = abs(e0) + 0.5 * x[3:] @ model.inertia(x[:3], P) @ x[3:]
    return drift / scale


def test_lagrangian_conserves_energy_paper_does_not():
    assert rk4_energy_drift("lagrangian") < 1e-6
    assert rk4_energy_drift("paper") > 1e-3


@pytest.mark.parametrize("variant", model.MODELS)
def test_regressor_times_p_is_H_vd_plus_C_v_plus_g(variant):
    """Y p of (13)-(15) equals H v̇ + C v + g for random (q, q̇, v, v̇) and masses."""
    for _ in range(20):
        q, qd, v, vd = (RNG.uniform(-3, 3, 3) for _ in range(4))
        p = PlantParams(M=RNG.uniform(1, 9), m1=RNG.uniform(1, 9), m2=RNG.uniform(1, 9))
        lhs = model.regressor(q, qd, v, vd, p, variant) @ model.parameter_vector(p)
        rhs = model.inertia(q, p) @ vd + model.coriolis(q, qd, p, variant) @ v + \
            model.gravity(q, p)
        np.testing.assert_allclose(lhs, rhs, atol=1e-10)


def test_positions_are_the_coordinates_of_the_lagrangian():
    """Independent of eq (10): the bobs' and the cart's velocities (central differences of
    ``positions``) give ½ q̇ᵀ H q̇, and the bobs' heights give V."""
    from pkg_plant.model import energy, inertia, positions

    p = PlantParams()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, qd = rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
        h = 1e-6
        ahead, behind = positions(q + h * qd, p), positions(q - h * qd, p)
        speeds = [((a[0] - b[0]) / (2 * h), (a[1] - b[1]) / (2 * h))
                  for a, b in zip(ahead, behind)]
        kinetic = 0.5 * sum(m * (vx * vx + vy * vy)
                            for m, (vx, vy) in zip((p.M, p.m1, p.m2), speeds))
        assert kinetic == pytest.approx(0.5 * qd @ inertia(q, p) @ qd, rel=1e-7)
        heights = [y for _, y in positions(q, p)[1:]]
        potential = p.g * (p.m1 * heights[0] + p.m2 * heights[1])
        assert energy(q, qd, p) == pytest.approx(kinetic + potential, rel=1e-6, abs=1e-6)
