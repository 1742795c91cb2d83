"""SVD of the rough Jacobian ∂f/∂x = 10·Ĥ⁻¹ on a grid, blended with radial basis weights.

Section 3: the SVD is taken once, before the control starts, at the 5 x 5 points
q1, q2 ∈ {-π, -π/2, 0, π/2, π}; in the loop U, D, V are the weighted sums with the normalised
weights d_ij = exp(-4((q1 - q1_ij)² + (q2 - q2_ij)²)).

An SVD is defined only up to the order and the signs of its singular pairs. Blending raw
decompositions can add u and -u, cancelling the vector; so the pairs are aligned first, each
grid point to an already aligned neighbour (order by the best overlap, then signs).
"""

from __future__ import annotations

import functools
import itertools
import math
from collections import deque

import numpy as np
from pkg_common.jit import compiled
from pkg_plant.params import PlantParams

from pkg_plant import model

PAPER_GRID = (-math.pi, -math.pi / 2, 0.0, math.pi / 2, math.pi)
PERMUTATIONS = [list(p) for p in itertools.permutations(range(3))]


def _align(reference_u, u, d, v):
    """Reorder and re-sign the singular triplets (u, d, v) to follow ``reference_u``."""
    best = max(PERMUTATIONS, key=lambda p: np.abs(np.sum(reference_u * u[:, p], axis=0)).sum())
    u, d, v = u[:, best], d[best], v[:, best]
    signs = np.where(np.sum(reference_u * u, axis=0) < 0, -1.0, 1.0)
    return u * signs, d, v * signs  # u_k d_k v_kᵀ is unchanged by flipping both


class SvdGrid:
    def __init__(self, estimate: PlantParams, gain: float = 10.0, grid=PAPER_GRID,
                 width: float = 4.0, align: bool = True):
        self.width = width
        n = len(grid)
        self.points, self.u, self.d, self.v = _factors(estimate, float(gain), tuple(grid), align)
        count = len(self.points)  # rows [U (9) | D (3) | V (9)]: one product blends all three
        self._stacked = np.hstack([self.u.reshape(count, 9), self.d, self.v.reshape(count, 9)])
        # (nodes, width, [q1 node][q2 node, factors]): blend_kernel's arguments after q1, q2
        self.kernel_args = (np.array(grid, dtype=float), float(width),
                            np.ascontiguousarray(self._stacked.reshape(n, n * 21)))

    def weights(self, q1: float, q2: float) -> np.ndarray:
        """The normalised d_ij. They factor, exp(-w(Δ1² + Δ2²)) = exp(-wΔ1²) exp(-wΔ2²), and
        the shift of each factor cancels in the normalisation."""
        nodes = self.kernel_args[0]
        w1, total1 = axis_weights(float(q1), nodes, self.width)
        w2, total2 = axis_weights(float(q2), nodes, self.width)
        return np.outer(w1, w2).ravel() / (total1 * total2)

    def blend(self, q1: float, q2: float):
        """(U, D, V) at (q1, q2): the weighted averages of the grid's aligned factors."""
        mixed = np.array(self.blend_flat(q1, q2))
        return mixed[:9].reshape(3, 3), mixed[9:12], mixed[12:].reshape(3, 3)

    def blend_flat(self, q1: float, q2: float) -> tuple:
        """U (row-major), D, V (row-major) at (q1, q2) as 21 floats (:func:`blend_kernel`)."""
        return blend_kernel(float(q1), float(q2), *self.kernel_args)


@functools.lru_cache(maxsize=64)  # a sweep builds the same grid for each point (10 ms each)
def _factors(estimate: PlantParams, gain: float, grid: tuple, align: bool):
    """(points, U, D, V) of gain·Ĥ⁻¹ on the grid, aligned; read-only, as they are shared."""
    points = np.array([(a, b) for a in grid for b in grid])
    us, ds, vs = [], [], []
    for q1, q2 in points:
        jac = gain * np.linalg.inv(model.inertia((q1, q2, 0.0), estimate))
        u, d, vt = np.linalg.svd(jac)
        us.append(u)
        ds.append(d)
        vs.append(vt.T)
    u, d, v = np.array(us), np.array(ds), np.array(vs)
    if align:
        _align_grid(points, u, d, v, len(grid))
    for array in (points, u, d, v):
        array.flags.writeable = False
    return points, u, d, v


def _align_grid(points, u, d, v, n: int) -> None:
    start = int(np.argmin(np.sum(points**2, axis=1)))  # the point nearest (0, 0)
    done, queue = {start}, deque([start])
    while queue:
        i = queue.popleft()
        r, c = divmod(i, n)
        for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            j = rr * n + cc
            if 0 <= rr < n and 0 <= cc < n and j not in done:
                u[j], d[j], v[j] = _align(u[i], u[j], d[j], v[j])
                done.add(j)
                queue.append(j)


@compiled
def axis_weights(value: float, nodes: np.ndarray, width: float):
    """exp(-width (value - node)²) over one axis's nodes, and their sum. Far from every node
    they underflow; shifting by the nearest node's distance keeps the ratios and makes the
    largest weight 1, so the product of two sums stays a normal float."""
    n = nodes.shape[0]
    w = np.empty(n)
    gaps = np.empty(n)  # (value - node)², written as a product: Python's ** 2 is libm's pow,
    total = 0.0  # which differs from x·x (numba's) in the last bit for 0.09 % of values
    for i in range(n):
        gaps[i] = (value - nodes[i]) * (value - nodes[i])
        w[i] = math.exp(-width * gaps[i])
        total += w[i]
    if not total > 1e-150:
        nearest = math.inf
        for i in range(n):
            nearest = min(nearest, gaps[i])
        total = 0.0
        for i in range(n):
            w[i] = math.exp(-width * (gaps[i] - nearest))
            total += w[i]
    return w, total


@compiled
def blend_kernel(q1: float, q2: float, nodes: np.ndarray, width: float, by_q1: np.ndarray):
    """Σ_i Σ_j d_ij [U|D|V]_ij at (q1, q2), summed over q1's nodes first, then q2's: U
    (row-major), D, V (row-major) as one (21,) array. ``by_q1``: [q1 node][q2 node, factor]."""
    w1, total1 = axis_weights(q1, nodes, width)
    w2, total2 = axis_weights(q2, nodes, width)
    n = nodes.shape[0]
    by_q2 = np.zeros(n * 21)
    for i in range(n):
        for j in range(n * 21):
            by_q2[j] += w1[i] * by_q1[i, j]
    scale = 1.0 / (total1 * total2)
    out = np.zeros(21)
    for j in range(n):
        weight = w2[j] * scale
        for f in range(21):
            out[f] += weight * by_q2[j * 21 + f]
    return out
