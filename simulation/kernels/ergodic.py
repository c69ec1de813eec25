"""Ergodic (spectral multiscale coverage) steps of the MRTA planner."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from simulation.kernels import JIT
from simulation.kernels.numeric import cos_sin


@njit(**JIT)
def cosine_table(x, wavenumber_per_m, n, cos_out, sin_out):
    """``cos_out[k] = cos(k w x)``, ``sin_out[k] = sin(k w x)`` for k < n, by rotating by the
    angle ``w x`` (one :func:`cos_sin`, then 4 multiplies per k; the error grows about linearly
    in k, below 1e-14 for k <= 48)."""
    c1, s1 = cos_sin(x * wavenumber_per_m)
    c, s = 1.0, 0.0
    for k in range(n):
        cos_out[k] = c
        sin_out[k] = s
        c, s = c * c1 - s * s1, s * c1 + c * s1


@njit(**JIT)
def mean_cosines(points, lengths, n_x, n_y):
    """``out[k, l]`` = mean over ``points`` (domain coordinates) of ``cos(k pi x / L1) cos(l pi y / L2)``,
    summed in point order."""
    out = np.zeros((n_x, n_y))
    cx, sx = np.empty(n_x), np.empty(n_x)
    cy, sy = np.empty(n_y), np.empty(n_y)
    for p in range(len(points)):
        cosine_table(points[p, 0], math.pi / lengths[0], n_x, cx, sx)
        cosine_table(points[p, 1], math.pi / lengths[1], n_y, cy, sy)
        for k in range(n_x):
            for m in range(n_y):
                out[k, m] += cx[k] * cy[m]
    return out / len(points)


@njit(**JIT)
def _stamp(covered, cell_m, origin, radius_m, points_xy, lo):
    """Mark the raster cells whose centre lies within ``radius_m`` of a point (domain coordinates
    shifted by ``lo`` to world ones)."""
    n_i, n_j = covered.shape
    reach = math.ceil(radius_m / cell_m) + 1
    r2 = (radius_m / cell_m) ** 2
    for p in range(len(points_xy)):
        lx = (points_xy[p, 0] + lo[0] - origin[0]) / cell_m
        ly = (points_xy[p, 1] + lo[1] - origin[1]) / cell_m
        i0, j0 = math.floor(lx), math.floor(ly)
        for i in range(max(i0 - reach, 0), min(i0 + reach + 1, n_i)):
            dx = i + 0.5 - lx
            for j in range(max(j0 - reach, 0), min(j0 + reach + 1, n_j)):
                dy = j + 0.5 - ly
                if dx * dx + dy * dy <= r2:
                    covered[i, j] = True


@njit(**JIT)
def smc_steps(paths, pos, heading, s_k, lam_over_h, inv_norms, mu_k, lengths, step_m, dt_s, max_steps,
              check_every_steps, coverage_target, covered, mask, n_mask, cell_m, origin, radii_m, lo, weights):
    """Spectral multiscale coverage by explicit Euler steps, with the stop test; see
    :mod:`simulation.planners.ergodic` for the law. Fills ``paths[1:steps + 1]`` (``paths[0]`` is
    the start) and updates ``pos``, ``heading``, ``s_k``, ``covered`` in place; returns
    ``(steps, coverage, metric_t, metric_v)``.

    Each step: per agent the cosine tables of its position (:func:`cosine_table`), then
    ``B = sum_k sum_l (Lambda_k / h_k) S_k grad prod cos`` as ``sum_k dcos_x[k] (sum_l w[k, l] cos_y[l])``
    (and likewise for y) in index order, the heading ``-B / |B|`` (kept when |B| is negligible),
    ``S_k += dt (sum_agents cos cos / h_k - N mu_k)`` in agent order, then the move with
    reflection at the domain's walls. Every ``check_every_steps`` steps the new positions' disks
    are stamped on ``covered`` and the covered share of ``mask`` is the stop test.
    O(steps N K1 K2).
    """
    n_agents = len(pos)
    n_x, n_y = s_k.shape
    cx = np.empty((n_agents, n_x))
    sx = np.empty((n_agents, n_x))
    cy = np.empty((n_agents, n_y))
    sy = np.empty((n_agents, n_y))
    w = np.empty((n_x, n_y))
    kx = np.empty(n_x)
    ky = np.empty(n_y)
    for k in range(n_x):
        kx[k] = k * math.pi / lengths[0]
    for m in range(n_y):
        ky[m] = m * math.pi / lengths[1]
    metric_t = []
    metric_v = []
    last_stamped = 0
    coverage = 0.0
    steps = 0
    while steps < max_steps:
        w_max = 0.0
        for k in range(n_x):
            for m in range(n_y):
                w[k, m] = lam_over_h[k, m] * s_k[k, m]
                w_max = max(w_max, abs(w[k, m]))
        for a in range(n_agents):
            cosine_table(pos[a, 0], math.pi / lengths[0], n_x, cx[a], sx[a])
            cosine_table(pos[a, 1], math.pi / lengths[1], n_y, cy[a], sy[a])
            bx = 0.0
            by = 0.0
            for k in range(n_x):
                t_cos = 0.0
                t_dcos = 0.0
                for m in range(n_y):
                    t_cos += w[k, m] * cy[a, m]
                    t_dcos += w[k, m] * (-ky[m] * sy[a, m])
                bx += (-kx[k] * sx[a, k]) * t_cos
                by += cx[a, k] * t_dcos
            b_norm = math.sqrt(bx * bx + by * by)
            if b_norm > 1e-12 * (1e-300 + w_max):
                heading[a, 0] = -bx / b_norm
                heading[a, 1] = -by / b_norm
        for k in range(n_x):
            for m in range(n_y):
                acc = 0.0
                for a in range(n_agents):
                    acc += cx[a, k] * cy[a, m]
                s_k[k, m] += dt_s * (acc * inv_norms[k, m] - n_agents * mu_k[k, m])
        steps += 1
        for a in range(n_agents):
            for d in range(2):
                p = abs(pos[a, d] + step_m[a] * heading[a, d])  # reflect at 0 and at L (a step is shorter than L)
                if p > lengths[d]:
                    p = max(min(2.0 * lengths[d] - p, lengths[d]), 0.0)
                pos[a, d] = p
                paths[steps, a, d] = p
        if steps % check_every_steps == 0 or steps == max_steps:
            for a in range(n_agents):
                _stamp(covered, cell_m, origin, radii_m[a], paths[last_stamped:steps + 1, a], lo)
            last_stamped = steps
            count = 0
            for i in range(covered.shape[0]):
                for j in range(covered.shape[1]):
                    if covered[i, j] and mask[i, j]:
                        count += 1
            coverage = count / n_mask
            time_s = steps * dt_s
            phi = 0.0
            for k in range(n_x):
                for m in range(n_y):
                    c = s_k[k, m] / (n_agents * time_s)
                    phi += weights[k, m] * c * c
            metric_t.append(time_s)
            metric_v.append(phi)
            if coverage >= coverage_target:
                break
    return steps, coverage, metric_t, metric_v
