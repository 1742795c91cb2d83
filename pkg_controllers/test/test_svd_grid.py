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
