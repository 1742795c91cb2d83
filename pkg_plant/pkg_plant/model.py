"""Equations of motion of the cart + double pendulum, eq (10), and the regressor (13)-(15).

H(q) q̈ + C(q, q̇) q̇ + g(q) = Q                                                        (2)

with q = [q1, q2, q3] = [pendulum_1, pendulum_2, cart]. Two variants of C:

- ``paper``: eq (10) as printed. Rows 1-2 carry -m_i L_i cos q_i q̇_i q̇_3, split between
  C_ii and C_i3 as eq (14) does.
- ``lagrangian``: what the Euler-Lagrange equations of the Lagrangian (1),
  L = ½ Σ H_ij q̇_i q̇_j - V(q) with V = -Σ m_i g L_i sin q_i, give:
  those row 1-2 terms cancel, and Ḣ - 2C is skew-symmetric.

The kernels are compiled (:mod:`pkg_common.jit`) and called by the stepper and the laws alike;
the functions below them take a :class:`PlantParams` and the model's name. No rclpy.
"""

from __future__ import annotations

import math

import numpy as np
from pkg_common.jit import compiled

from .params import MODELS, PlantParams


# ---- the compiled kernels (pkg_common.jit): floats and tuples, ``k`` a PlantProducts -------
@compiled
def inertia_entries(q1: float, q2: float, k) -> tuple:
    """The non-zero entries (H11, H22, H13, H23, H33) of H(q), eq (10)."""
    return k.h11, k.h22, k.neg_m1_l1 * math.sin(q1), k.neg_m2_l2 * math.sin(q2), k.total_mass


@compiled
def coriolis_entries(q, qd, k, paper: bool) -> tuple:
    """The non-zero entries (C11, C13, C22, C23, C31, C32) of C(q, q̇); ``paper``: eq (10)
    as printed, else the Lagrangian's."""
    a1 = k.neg_m1_l1 * math.cos(q[0])  # ∂H13/∂q1
    a2 = k.neg_m2_l2 * math.cos(q[1])  # ∂H23/∂q2
    if paper:  # eq (10) rows 1-2, split as in eq (14)
        return 0.5 * a1 * qd[2], 0.5 * a1 * qd[0], 0.5 * a2 * qd[2], 0.5 * a2 * qd[1], \
            a1 * qd[0], a2 * qd[1]
    return 0.0, 0.0, 0.0, 0.0, a1 * qd[0], a2 * qd[1]


@compiled
def bias_kernel(q, qd, k, paper: bool) -> tuple:
    """h(q, q̇) = C(q, q̇) q̇ + g(q), with g of eq (10): V = -Σ m_i g L_i sin q_i."""
    c11, c13, c22, c23, c31, c32 = coriolis_entries(q, qd, k, paper)
    return (c11 * qd[0] + c13 * qd[2] + k.neg_m1_g_l1 * math.cos(q[0]),
            c22 * qd[1] + c23 * qd[2] + k.neg_m2_g_l2 * math.cos(q[1]),
            c31 * qd[0] + c32 * qd[1] + 0.0)


@compiled
def solve_inertia_kernel(q, k, rhs) -> tuple:
    """H(q)⁻¹ rhs, using the arrow shape of H (zero H12): no general 3x3 solve."""
    h11, h22, h13, h23, h33 = inertia_entries(q[0], q[1], k)
    r1, r2, r3 = rhs
    # Schur complement of the diagonal block: M + m1 cos² q1 + m2 cos² q2 > 0, so that
    # h11·h22·schur = m1 L1² m2 L2² (M + m1 + m2 - m1 sin² q1 - m2 sin² q2) = det H, eq (11).
    schur = h33 - h13 * h13 / h11 - h23 * h23 / h22
    x3 = (r3 - h13 * r1 / h11 - h23 * r2 / h22) / schur
    return (r1 - h13 * x3) / h11, (r2 - h23 * x3) / h22, x3


@compiled
def forward_dynamics_kernel(q, qd, force, k, paper: bool) -> tuple:
    """q̈ = H⁻¹ (Q - C q̇ - g), eq (2) solved for the accelerations."""
    h = bias_kernel(q, qd, k, paper)
    return solve_inertia_kernel(q, k, (force[0] - h[0], force[1] - h[1], force[2] - h[2]))


@compiled
def regressor_kernel(q, qd, v, vd, L1: float, L2: float, g: float, paper: bool) -> tuple:
    """The non-zero entries (Y11, Y22, Y31, Y32, Y33) of Y(q, q̇, v, v̇), eqs (13)-(15)."""
    s1, c1 = math.sin(q[0]), math.cos(q[0])
    s2, c2 = math.sin(q[1]), math.cos(q[1])
    # (13): inertia; (15): gravity
    y11 = L1 * L1 * vd[0] - L1 * s1 * vd[2] - L1 * g * c1
    y22 = L2 * L2 * vd[1] - L2 * s2 * vd[2] - L2 * g * c2
    y31 = -L1 * s1 * vd[0] - L1 * c1 * qd[0] * v[0]  # (13) + (14), row 3
    y32 = -L2 * s2 * vd[1] - L2 * c2 * qd[1] * v[1]
    if paper:  # (14), rows 1-2
        y11 -= L1 * c1 * (qd[2] * v[0] + qd[0] * v[2]) / 2.0
        y22 -= L2 * c2 * (qd[2] * v[1] + qd[1] * v[2]) / 2.0
    return y11, y22, y31, y32, vd[2]


# ---- the Python interface: PlantParams and the model's name ------------------------------
def is_paper(model: str) -> bool:
    """The kernels' flag for the model variant; an unknown name is refused here."""
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; expected one of {', '.join(MODELS)}")
    return model == "paper"


def _vec(values) -> tuple:
    return float(values[0]), float(values[1]), float(values[2])


def inertia(q, p: PlantParams) -> np.ndarray:
    """H(q) of eq (10)."""
    h11, h22, h13, h23, h33 = inertia_entries(float(q[0]), float(q[1]), p.products)
    return np.array([[h11, 0.0, h13], [0.0, h22, h23], [h13, h23, h33]])


def coriolis(q, qd, p: PlantParams, model: str) -> np.ndarray:
    """C(q, q̇), linear in q̇, with C q̇ the velocity terms of eq (10) (or of the Lagrangian)."""
    c11, c13, c22, c23, c31, c32 = coriolis_entries(_vec(q), _vec(qd), p.products,
                                                    is_paper(model))
    return np.array([[c11, 0.0, c13], [0.0, c22, c23], [c31, c32, 0.0]])


def gravity(q, p: PlantParams) -> np.ndarray:
    """g(q) of eq (10)."""
    return np.array(bias_kernel(_vec(q), (0.0, 0.0, 0.0), p.products, True))


def bias(q, qd, p: PlantParams, model: str) -> tuple[float, float, float]:
    """h(q, q̇) = C(q, q̇) q̇ + g(q) as three floats."""
    return bias_kernel(_vec(q), _vec(qd), p.products, is_paper(model))


def solve_inertia(q, p: PlantParams, rhs) -> tuple[float, float, float]:
    """H(q)⁻¹ rhs (:func:`solve_inertia_kernel`)."""
    return solve_inertia_kernel(_vec(q), p.products, _vec(rhs))


def forward_dynamics(q, qd, force, p: PlantParams, model: str) -> tuple[float, float, float]:
    """q̈ = H⁻¹ (Q - C q̇ - g), eq (2) solved for the accelerations."""
    return forward_dynamics_kernel(_vec(q), _vec(qd), _vec(force), p.products, is_paper(model))


def positions(q, p: PlantParams) -> tuple:
    """(pivot, bob 1, bob 2) as (x, y) [m] in the plane of motion, x along the rail and y up:
    both links hang from the cart's pivot at (q3, 0), bob i at (q3 + L_i cos q_i,
    -L_i sin q_i). These are the coordinates whose kinetic energy is ½ q̇ᵀ H q̇ of eq (10)
    (masses at the bobs, M at the pivot) and whose heights give V = -Σ m_i g L_i sin q_i."""
    x = q[2]
    return ((x, 0.0), (x + p.L1 * math.cos(q[0]), -p.L1 * math.sin(q[0])),
            (x + p.L2 * math.cos(q[1]), -p.L2 * math.sin(q[1])))


def energy(q, qd, p: PlantParams) -> float:
    """Total energy ½ q̇ᵀ H q̇ + V(q) of the Lagrangian (1), V = -Σ m_i g L_i sin q_i."""
    qd = np.asarray(qd, dtype=float)
    kinetic = 0.5 * qd @ inertia(q, p) @ qd
    potential = -p.m1 * p.g * p.L1 * math.sin(q[0]) - p.m2 * p.g * p.L2 * math.sin(q[1])
    return float(kinetic + potential)


def parameter_vector(p: PlantParams) -> np.ndarray:
    """p = [m1, m2, M + m1 + m2], the parameters the Slotine-Li law adapts, eq (13)."""
    return np.array([p.m1, p.m2, p.M + p.m1 + p.m2])


def regressor_entries(q, qd, v, vd, p: PlantParams, model: str):
    """The non-zero entries (Y11, Y22, Y31, Y32, Y33) of Y(q, q̇, v, v̇), eqs (13)-(15).

    Only the geometry (L1, L2, g) of ``p`` is used: the masses are what Y multiplies.
    """
    return regressor_kernel(_vec(q), _vec(qd), _vec(v), _vec(vd), p.L1, p.L2, p.g,
                            is_paper(model))


def regressor(q, qd, v, vd, p: PlantParams, model: str) -> np.ndarray:
    """Y(q, q̇, v, v̇) with Y p = H v̇ + C v + g, the sum of eqs (13), (14) and (15)."""
    y11, y22, y31, y32, y33 = regressor_entries(q, qd, v, vd, p, model)
    return np.array([[y11, 0.0, 0.0], [0.0, y22, 0.0], [y31, y32, y33]])
