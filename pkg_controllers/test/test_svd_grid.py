"""The SVD grid: aligned factors reproduce 10·Ĥ⁻¹, and blending never cancels a vector."""

import numpy as np
from pkg_controllers.svd_grid import SvdGrid
from pkg_plant.params import ROUGH_MODEL

from pkg_plant import model

FINE = np.linspace(-np.pi, np.pi, 61)


def min_column_norm(grid):
    worst = np.inf
    for q1 in FINE:
        for q2 in FINE:
            u, _, v = grid.blend(q1, q2)
            worst = min(worst, np.linalg.norm(u, axis=0).min(), np.linalg.norm(v, axis=0).min())
    return worst


def test_aligned_factors_still_decompose_the_jacobian():
    grid = SvdGrid(ROUGH_MODEL)
    for (q1, q2), u, d, v in zip(grid.points, grid.u, grid.d, grid.v):
        jac = 10 * np.linalg.inv(model.inertia((q1, q2, 0.0), ROUGH_MODEL))
        np.testing.assert_allclose(u @ np.diag(d) @ v.T, jac, atol=1e-12)
        np.testing.assert_allclose(u.T @ u, np.eye(3), atol=1e-12)


def test_blend_never_cancels_a_singular_vector():
    assert min_column_norm(SvdGrid(ROUGH_MODEL)) > 0.5


def test_without_alignment_the_blend_does_cancel():
    """The check above can fail: raw LAPACK factors cancel somewhere on the grid."""
    assert min_column_norm(SvdGrid(ROUGH_MODEL, align=False)) < 0.3


def test_weights_are_normalised_and_peak_at_grid_points():
    grid = SvdGrid(ROUGH_MODEL)
    w = grid.weights(np.pi / 2, 0.0)
    assert abs(w.sum() - 1.0) < 1e-12
    assert np.allclose(grid.points[np.argmax(w)], (np.pi / 2, 0.0))


def test_blend_is_the_papers_weighted_sum():
    """Section 3's d_ij over the 25 points, normalised, times each point's factors; the grid
    sums the separable weights axis by axis, which must give the same numbers."""
    grid = SvdGrid(ROUGH_MODEL)
    rng = np.random.default_rng(7)
    for q1, q2 in [*rng.uniform(-4, 4, size=(50, 2)), (0.0, 0.0), (np.pi, -np.pi)]:
        d = np.exp(-4.0 * ((q1 - grid.points[:, 0]) ** 2 + (q2 - grid.points[:, 1]) ** 2))
        d /= d.sum()
        u, s, v = grid.blend(q1, q2)
        np.testing.assert_allclose(u, np.einsum("i,ijk->jk", d, grid.u), rtol=0, atol=1e-13)
        np.testing.assert_allclose(s, d @ grid.d, rtol=1e-13)
        np.testing.assert_allclose(v, np.einsum("i,ijk->jk", d, grid.v), rtol=0, atol=1e-13)
        np.testing.assert_allclose(grid.weights(q1, q2), d, rtol=1e-12, atol=1e-300)
