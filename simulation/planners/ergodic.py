"""Spectral multiscale coverage (SMC) of a rectangle: ergodic feedback trajectories for a team.

Reference: G. Mathew and I. Mezic, "Metrics for ergodicity and design of ergodic dynamics for
multi-agent systems", Physica D 240 (2011) 432-442. On the domain [0, L1] x [0, L2]:

* basis   f_k(x) = prod_j cos(k_j pi x_j / L_j) / h_k,  h_k = sqrt(L1 L2 e_k1 e_k2), e_0 = 1,
  e_k = 1/2 otherwise (so that ||f_k|| = 1);
* target  mu uniform, mu_k = <mu, f_k> = 1 / h_0 for k = 0 and 0 otherwise; with a ``region``
  (the part of the rectangle to cover on a polygon map) mu is uniform on it, and mu_k is the mean
  of f_k over the coverage raster's cell centres inside it (a midpoint rule; SMC takes any target
  density, Mathew & Mezic Sec. 2);
* statistics of a team of N agents  c_k(t) = 1/(N t) sum_j int_0^t f_k(x_j(tau)) dtau;
* metric  phi(t) = sum_k Lambda_k |c_k(t) - mu_k|^2,  Lambda_k = (1 + |k|^2)^(-3/2)  (n = 2);
* feedback  u_j = -u_max,j B_j / |B_j|,  B_j = sum_k Lambda_k S_k grad f_k(x_j),
  S_k(t) = N t (c_k(t) - mu_k)  (the paper's first-order SMC law; a positive factor on S_k does
  not change the direction).

Choices made here (the paper leaves them open):

* Integration: explicit Euler with one common time step for the team,
  dt = min_j (min(step_fraction * r_s,j, L_min / 8) / u_max,j), so the slowest-stepping agent
  moves step_fraction * r_s per step (default r_s / 2), less in slivers (L_min: the domain's
  short side), where coarser steps leave the feedback unable to steer. A step leaving the domain is reflected back
  into it (clipping instead would park the agent on the boundary: grad f_k has no normal
  component there, so the boundary is invariant under the feedback and the agent would only
  slide along it); starts are projected strictly inside for the same reason.
* Guard |B_j| = 0 (always at t = 0, when S = 0): the agent keeps its previous heading; the
  initial heading is drawn from ``seed``, which is the only randomness.
* Domain inset: agents move on the region shrunk by ``inset_fraction * r_s`` per side (capped at
  a quarter of the side), because a sensing disk centred on the region's border would spend half
  its footprint outside; the coverage test below still scores the full region.
* Basis size: K_j = clip(round(L_j / r_s), 4, k_max) per axis, one cosine half-wave per footprint
  radius, capped (k_max = 48) to bound the per-step cost O(K1 K2).
* Stop criterion: every ``check_every_steps`` steps (default: 1/40 of the expected run of about
  three lawnmower lengths, clipped to [2, 200]) the new positions' sensing disks are stamped
  on a raster of the region (cell = r_s / 4, a cell counts when its centre lies in a disk);
  stop when the covered fraction reaches
  ``coverage_target`` (default 0.97) or when the team's total path length reaches
  ``max_path_factor`` times the lawnmower length area / (2 r_s) (horizon cap).
  Equal-weight team statistics follow the paper; agents with different speeds therefore count
  equally per unit time.

Complexity: O(steps * N * K1 * K2) time, O(K1 K2 + steps * N) memory.

Example:
    >>> run = smc_coverage((0.0, 0.0, 100.0, 60.0), [(0.0, 0.0)], [5.0], [10.0], seed=0)
    >>> run.coverage_fraction >= 0.97
    True
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

K_MIN = 4
K_MAX = 48


@dataclass(frozen=True)
class ErgodicRun:
    """Result of one SMC run on a region.

    ``paths_xy`` holds one (steps + 1, 2) array per agent (world coordinates, starting at the
    agent's start projected into the domain); ``metric`` the ergodic metric phi at the times
    ``metric_time_s`` (the coverage checks); ``coverage_fraction`` the conservative raster
    estimate of the region covered by the team's sensing disks at the last check.
    """

    paths_xy: list[np.ndarray]
    time_s: float
    coverage_fraction: float
    reached_target: bool
    metric_time_s: np.ndarray
    metric: np.ndarray
    n_basis: tuple[int, int]


def basis_counts(width_m: float, height_m: float, sensing_radius_m: float) -> tuple[int, int]:
    """Cosine basis functions per axis: one half-wave per sensing radius, clipped to [4, 48].

    >>> basis_counts(400.0, 800.0, 12.0)
    (33, 48)
    """
    if sensing_radius_m <= 0.0:
        raise ValueError(f"sensing radius must be positive, got {sensing_radius_m}")
    return tuple(int(np.clip(round(side / sensing_radius_m), K_MIN, K_MAX)) for side in (width_m, height_m))


def sobolev_weights(n_x: int, n_y: int) -> np.ndarray:
    """Lambda_k = (1 + |k|^2)^(-3/2) on the (n_x, n_y) index grid (Mathew & Mezic, n = 2)."""
    k1, k2 = np.meshgrid(np.arange(n_x), np.arange(n_y), indexing="ij")
    base = (1.0 + k1**2 + k2**2).ravel()
    # The C library's pow per element: numpy's own AVX-512 power differs in the last bit.
    return np.array([math.pow(v, -1.5) for v in base.tolist()]).reshape(k1.shape)


def basis_norms(n_x: int, n_y: int, width_m: float, height_m: float) -> np.ndarray:
    """h_k = sqrt(int cos^2(k1 pi x / L1) cos^2(k2 pi y / L2)) on [0, L1] x [0, L2]."""
    e1 = np.where(np.arange(n_x) == 0, 1.0, 0.5)
    e2 = np.where(np.arange(n_y) == 0, 1.0, 0.5)
    return np.sqrt(width_m * height_m * np.outer(e1, e2))


def ergodic_metric(s_k: np.ndarray, time_s: float, n_agents: int, weights: np.ndarray) -> float:
    """phi(t) = sum_k Lambda_k (c_k - mu_k)^2 with c_k - mu_k = S_k / (N t)."""
    if time_s <= 0.0:
        raise ValueError("the ergodic metric needs t > 0")
    return float(np.sum(weights * (s_k / (n_agents * time_s)) ** 2))


class _CoverageRaster:
    """Raster of a region's cells whose centre lies in some sampled sensing disk (stop test only).

    The path is sampled every step (<= r_s / 2), so the union of sampled disks lies within the
    swept capsule (it misses thin lenses near the capsule's edge: half-width >= 0.968 r_s).
    """

    def __init__(self, bounds_m: tuple[float, float, float, float], radii_m: np.ndarray, region=None):
        x0, y0, x1, y1 = bounds_m
        self.cell_m = float(radii_m.min()) / 4.0
        self.origin = np.array([x0, y0])
        self.shape = (max(1, int(np.ceil((x1 - x0) / self.cell_m))), max(1, int(np.ceil((y1 - y0) / self.cell_m))))
        self.covered = np.zeros(self.shape, dtype=bool)
        if region is not None:  # the cells to cover
            self.mask = shapely.contains_xy(region, *self.centres_xy().T).reshape(self.shape)
            if not self.mask.any():
                raise ValueError("the region to cover holds no raster cell centre")
        else:
            self.mask = np.ones(self.shape, dtype=bool)

    def centres_xy(self) -> np.ndarray:
        """(n, 2) world coordinates of the cell centres, row-major over ``shape``."""
        i, j = np.meshgrid(np.arange(self.shape[0]), np.arange(self.shape[1]), indexing="ij")
        return self.origin + (np.column_stack([i.ravel(), j.ravel()]) + 0.5) * self.cell_m


def smc_coverage(
    bounds_m: tuple[float, float, float, float],
    starts_xy: Sequence[tuple[float, float]],
    speeds_mps: Sequence[float],
    sensing_radii_m: Sequence[float],
    seed: int,
    *,
    coverage_target: float = 0.97,
    max_path_factor: float = 8.0,
    step_fraction: float = 0.5,
    inset_fraction: float = 0.5,
    check_every_steps: int | None = None,
    n_basis: tuple[int, int] | None = None,
    region=None,
) -> ErgodicRun:
    """Run first-order SMC for a team on the rectangle ``bounds_m = (x0, y0, x1, y1)``.

    ``region`` (a shapely geometry inside the rectangle, optional): cover only that part; the
    target density is uniform on it and the stop test scores its cells (see the module docstring).

    Agents start at ``starts_xy`` projected into the (inset) domain and move at their constant
    ``speeds_mps`` until the stop criterion of the module docstring holds. Deterministic for a
    fixed ``seed``. Raises ValueError on empty teams, mismatched lengths or degenerate input.
    """
    from simulation.kernels.ergodic import mean_cosines, smc_steps  # numba: loaded only when planning
    from simulation.kernels.numeric import cos_sin

    x0, y0, x1, y1 = (float(b) for b in bounds_m)
    if not (x1 > x0 and y1 > y0):
        raise ValueError(f"region bounds must have positive extent, got {bounds_m}")
    starts = np.asarray(starts_xy, dtype=float).reshape(-1, 2)
    speeds = np.asarray(speeds_mps, dtype=float)
    radii = np.asarray(sensing_radii_m, dtype=float)
    n_agents = len(starts)
    if n_agents == 0 or len(speeds) != n_agents or len(radii) != n_agents:
        raise ValueError("starts, speeds and sensing radii must be non-empty and of equal length")
    if np.any(speeds <= 0.0) or np.any(radii <= 0.0):
        raise ValueError("speeds and sensing radii must be positive")
    if not 0.0 < coverage_target <= 1.0:
        raise ValueError(f"coverage_target must be in (0, 1], got {coverage_target}")

    # Agents live on the inset domain [0, L1] x [0, L2] (shifted by `lo`).
    inset = np.minimum(inset_fraction * radii.min(), 0.25 * np.array([x1 - x0, y1 - y0]))
    lo = np.array([x0, y0]) + inset
    lengths = np.array([x1 - x0, y1 - y0]) - 2.0 * inset
    n_x, n_y = n_basis if n_basis is not None else basis_counts(lengths[0], lengths[1], radii.min())
    weights = sobolev_weights(n_x, n_y)
    inv_norms = 1.0 / basis_norms(n_x, n_y, lengths[0], lengths[1])
    lam_over_h = weights * inv_norms  # B uses Lambda_k S_k grad f_k = (Lambda_k / h_k) S_k grad prod cos
    raster = _CoverageRaster((x0, y0, x1, y1), radii, region)
    mu_k = np.zeros((n_x, n_y))
    mu_k[0, 0] = inv_norms[0, 0]  # <1/(L1 L2), f_0> = 1 / h_0: the uniform target's only nonzero coefficient
    if region is not None:
        inside = raster.centres_xy()[raster.mask.ravel()] - lo
        mu_k = mean_cosines(inside, lengths, n_x, n_y) * inv_norms

    # Steps also stay below 1/8 of the domain's short side, or the feedback cannot steer in slivers.
    step_cap_m = max(lengths.min(), 1e-9) / 8.0
    dt_s = float(np.min(np.minimum(step_fraction * radii, step_cap_m) / speeds))
    step_m = speeds * dt_s
    lawnmower_m = ((x1 - x0) * (y1 - y0) if region is None else region.area) / (2.0 * radii.mean())
    max_steps = int(np.ceil(max_path_factor * lawnmower_m / step_m.sum()))
    if check_every_steps is None:  # about 1/40 of the expected run (~3 lawnmower lengths)
        check_every_steps = int(np.clip(round(3.0 * lawnmower_m / step_m.sum() / 40.0), 2, 200))
    if check_every_steps < 1:
        raise ValueError(f"check_every_steps must be >= 1, got {check_every_steps}")

    rng = np.random.default_rng(seed)
    angles = rng.uniform(0.0, 2.0 * np.pi, n_agents)
    heading = np.array([cos_sin(angle) for angle in angles]).reshape(n_agents, 2)
    # Domain coordinates; starts strictly inside, because the boundary is invariant under SMC
    # (grad f_k has no normal component there) and an agent on it would only slide along it.
    margin = np.minimum(0.5 * step_m.min(), 0.25 * lengths)
    pos = np.clip(starts - lo, margin, lengths - margin)
    paths = np.empty((max_steps + 1, n_agents, 2))
    paths[0] = pos
    # Control from S_k(t) and x(t); then S_k accumulates [t, t + dt] at x(t) (left Riemann sum).
    steps, coverage, metric_t, metric_v = smc_steps(
        paths, pos, heading, np.zeros((n_x, n_y)), lam_over_h, inv_norms, mu_k, lengths, step_m, dt_s, max_steps,
        check_every_steps, coverage_target, raster.covered, raster.mask, int(raster.mask.sum()), raster.cell_m,
        raster.origin, radii, lo, weights)
    world_paths = [paths[: steps + 1, agent] + lo for agent in range(n_agents)]
    return ErgodicRun(
        paths_xy=world_paths,
        time_s=steps * dt_s,
        coverage_fraction=coverage,
        reached_target=coverage >= coverage_target,
        metric_time_s=np.asarray(metric_t),
        metric=np.asarray(metric_v),
        n_basis=(int(n_x), int(n_y)),
    )
