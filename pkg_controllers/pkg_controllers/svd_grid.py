"""SVD of the rough Jacobian ∂f/∂x = 10·Ĥ⁻¹ on a grid, blended with radial basis weights.

Section 3: the SVD is taken once, before the control starts, at the 5 x 5 points
q1, q2 ∈ {-π, -π/2, 0, π/2, π}; in the loop U, D, V are the weighted sums with the normalised
weights d_ij = exp(-4((q1 - q1_ij)² + (q2 - q2_ij)²)).

An SVD is defined only up to the order and the signs of its singular pairs. Blending raw
decompositions can add u and -u, cancelling the vector; so the pairs are aligned first, each
grid point to an already aligned neighbour (order by the best overlap, then signs).
"""

from __future__ import annotations

import itertools
import math
from collections import deque

import numpy as np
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
        self.points = np.array([(a, b) for a in grid for b in grid])
        self.width = width
        n = len(grid)
        us, ds, vs = [], [], []
        for q1, q2 in self.points:
            jac = gain * np.linalg.inv(model.inertia((q1, q2, 0.0), estimate))
            u, d, vt = np.linalg.svd(jac)
            us.append(u)
            ds.append(d)
            vs.append(vt.T)
        self.u, self.d, self.v = np.array(us), np.array(ds), np.array(vs)
        if align:
            self._align_grid(n)
        count = len(self.points)  # rows [U (9) | D (3) | V (9)]: one product blends all three
        self._stacked = np.hstack([self.u.reshape(count, 9), self.d, self.v.reshape(count, 9)])
        self._nodes = tuple(float(a) for a in grid)
        # [q1 node][q2 node, factors] for the two-stage blend of ``blend_flat``
        self._by_q1 = self._stacked.reshape(n, n * 21)

    def _align_grid(self, n: int) -> None:
        start = int(np.argmin(np.sum(self.points**2, axis=1)))  # the point nearest (0, 0)
        done, queue = {start}, deque([start])
        while queue:
            i = queue.popleft()
            r, c = divmod(i, n)
            for rr, cc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                j = rr * n + cc
                if 0 <= rr < n and 0 <= cc < n and j not in done:
                    self.u[j], self.d[j], self.v[j] = _align(
                        self.u[i], self.u[j], self.d[j], self.v[j])
                    done.add(j)
                    queue.append(j)

    def _axis_weights(self, value: float) -> tuple[list, float]:
        """exp(-width (value - node)²) over one axis's nodes, and their sum. Far from every
        node they underflow; shifting by the nearest node's distance keeps the ratios and
        makes the largest weight 1, so the product of two sums stays a normal float."""
        width = self.width
        w = [math.exp(-width * (value - node) ** 2) for node in self._nodes]
        total = sum(w)
        if not total > 1e-150:
            nearest = min((value - node) ** 2 for node in self._nodes)
            w = [math.exp(-width * ((value - node) ** 2 - nearest)) for node in self._nodes]
            total = sum(w)
        return w, total

    def weights(self, q1: float, q2: float) -> np.ndarray:
        """The normalised d_ij. They factor, exp(-w(Δ1² + Δ2²)) = exp(-wΔ1²) exp(-wΔ2²), and
        the shift of each factor cancels in the normalisation."""
        (w1, total1), (w2, total2) = self._axis_weights(q1), self._axis_weights(q2)
        return np.outer(w1, w2).ravel() / (total1 * total2)

    def blend(self, q1: float, q2: float):
        """(U, D, V) at (q1, q2): the weighted averages of the grid's aligned factors."""
        mixed = np.array(self.blend_flat(q1, q2))
        return mixed[:9].reshape(3, 3), mixed[9:12], mixed[12:].reshape(3, 3)

    def blend_flat(self, q1: float, q2: float) -> list:
        """U (row-major), D, V (row-major) at (q1, q2) as one flat list of 21 floats:
        Σ_i Σ_j d_ij [U|D|V]_ij, summed over q1's nodes first, then q2's.

        Per FPT/SVD step: 2 x 5 math.exp and two small products take about a third of the
        time of numpy's exp over the 25 points and one (25,)@(25, 21) product (10.9 µs on
        this machine; numpy's per-call cost dominates on arrays this small; bench_core)."""
        (w1, total1), (w2, total2) = self._axis_weights(q1), self._axis_weights(q2)
        scale = 1.0 / (total1 * total2)
        by_q2 = np.dot(w1, self._by_q1).reshape(len(w2), 21)
        return np.dot([w * scale for w in w2], by_q2).tolist()
