"""Reference of simulation.kernels.partition (the area partition's cut search and boundary sweeps):
the readable statement of the algorithm, in Python, which the kernels must equal bit for bit."""
from __future__ import annotations

import math

import numpy as np

from simulation.planners import partition


class Boundary(partition._ConvexBoundary):
    """``partition._ConvexBoundary`` with its area sweeps in Python: the area of an arc's polygon,
    and the boundary parameter at which a cut from ``a`` (forwards) or ``b`` (backwards) encloses
    ``area_m2``, summed triangle by triangle from the cut's fixed end."""

    def arc_area(self, a, b):
        return partition._shoelace(self.arc_polygon(a, b))

    def solve_forward(self, a, area_m2):
        n = len(self.xy)
        k_a, off_a = self._edge_at(a)
        origin = self.point(a)
        walked = self.edge_len[k_a] - off_a
        k = (k_a + 1) % n
        done = 0.0
        for _ in range(n - 1):
            k_next = (k + 1) % n
            tri = abs(_tri(origin, self.xy[k], self.xy[k_next]))
            if done + tri >= area_m2 and tri > 0.0:
                return a + walked + (area_m2 - done) / tri * self.edge_len[k]
            done += tri
            walked += self.edge_len[k]
            k = k_next
        return a + self.perimeter

    def solve_backward(self, b, area_m2):
        n = len(self.xy)
        k_b, off_b = self._edge_at(b)
        origin = self.point(b)
        walked = off_b
        k = k_b
        done = 0.0
        for _ in range(n - 1):
            k_prev = (k - 1) % n
            tri = abs(_tri(origin, self.xy[k], self.xy[k_prev]))
            if done + tri >= area_m2 and tri > 0.0:
                return b - walked - (area_m2 - done) / tri * self.edge_len[k_prev]
            done += tri
            walked += self.edge_len[k_prev]
            k = k_prev
        return b - self.perimeter


def _tri(p, q, r):
    return 0.5 * ((q[0] - p[0]) * (r[1] - p[1]) - (r[0] - p[0]) * (q[1] - p[1]))



def best_cut(boundary, s_sites, areas):
    """``partition._best_cut``: over every first site i and group size g, the cut that separates
    the g sites' share of area with the shortest chord relative to sqrt(smaller side), scored on
    a 9-point grid of its feasible interval, then refined by golden-section search.
    Returns ``(i, g, a, b)``."""
    k = len(s_sites)
    per = boundary.perimeter
    best = None
    for i in range(k):
        unwrapped = [s_sites[(i + m) % k] + per * ((i + m) // k) for m in range(-1, k)]
        for g in range(1, k):
            alpha0, alpha1 = unwrapped[0], unwrapped[1]
            beta0, beta1 = unwrapped[g], unwrapped[g + 1]
            need = sum(areas[(i + m) % k] for m in range(g))
            if not boundary.arc_area(alpha1, beta0) <= need <= boundary.arc_area(alpha0, beta1) + 1e-12 * boundary.area:
                continue
            a_lo = alpha0 if boundary.solve_forward(alpha0, need) >= beta0 else boundary.solve_backward(beta0, need)
            a_hi = alpha1 if boundary.solve_forward(alpha1, need) <= beta1 else boundary.solve_backward(beta1, need)
            a_lo, a_hi = min(a_lo, a_hi), max(a_lo, a_hi)
            smaller = min(need, boundary.area - need)

            def score(a, need=need, beta0=beta0, beta1=beta1, smaller=smaller):
                b = min(max(boundary.solve_forward(a, need), beta0), beta1)
                return math.dist(boundary.point(a), boundary.point(b)) / math.sqrt(smaller)

            grid = np.linspace(a_lo, a_hi, 9)
            scores = [score(a) for a in grid]
            m_best = int(np.argmin(scores))
            if best is None or scores[m_best] < best[0] - 1e-12:
                bracket = (grid[max(m_best - 1, 0)], grid[min(m_best + 1, 8)])
                best = (scores[m_best], i, g, float(grid[m_best]), bracket, need, beta0, beta1, score)
    _, i, g, a, (lo, hi), need, beta0, beta1, score = best
    ratio = (math.sqrt(5.0) - 1.0) / 2.0  # golden-section refinement, never worse than the incumbent
    x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    f1, f2 = score(x1), score(x2)
    for _ in range(40):
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - ratio * (hi - lo)
            f1 = score(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + ratio * (hi - lo)
            f2 = score(x2)
    x = x1 if f1 <= f2 else x2
    a = x if score(x) <= score(a) else a
    b = min(max(boundary.solve_forward(a, need), beta0), beta1)
    return i, g, a, b
