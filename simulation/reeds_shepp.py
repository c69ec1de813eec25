"""Shortest Reeds-Shepp paths, vectorised over many pose pairs, and their sampling.

Reference: J. A. Reeds and L. A. Shepp, "Optimal paths for a car that goes both forwards and
backwards", Pacific J. Math. 145(2), 1990, formulas 8.1-8.11 (pp. 390-391). A shortest path
between two poses for a car with turning radius r that may reverse is one of 48 words over
L (left arc), R (right arc), S (straight), with at most two cusps and five segments. The
words come from eight base formulas (LSL, LSR, L|R|L, L R|L R, L|R L|R, L|R S L, L|R S R,
L|R S L|R) and the three symmetries of the problem:

- timeflip (drive the word backwards): goal (-x, y, -phi), every length negated;
- reflect (mirror in the x axis): goal (x, -y, -phi), left and right swapped;
- backwards (read the word in reverse order): goal expressed in the goal frame, for the
  families that are not palindromes (C|C|C and C C|S C).

The search over the 44 candidates and the sampling of a chain run compiled, one pose pair at a
time (simulation.kernels.reeds_shepp): O(N) for N pairs with no per-call numpy overhead, so the
executor's typical chains of tens of waypoints cost as much per pair as long ones (measured:
docs/performance.md, benchmarks/bench_executor.py).

Conventions: a pose is (x_m, y_m, heading_rad). A path is up to five segments, each a
steering sign (+1 left, 0 straight, -1 right; the curvature is steer / r) and a signed length
in metres (positive forward, negative reverse). Unused slots have length 0.

Example:
    >>> import numpy as np
    >>> paths = shortest_paths(np.array([[0.0, 0.0, 0.0]]), np.array([[5.0, 0.0, 0.0]]), 1.0)
    >>> float(paths.total_length_m[0])
    5.0
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_SEGMENTS = 5


@dataclass(frozen=True)
class ReedsSheppPaths:
    """Shortest paths for N pose pairs: ``steer`` (N, 5) int8 and ``length_m`` (N, 5) signed."""

    steer: np.ndarray
    length_m: np.ndarray

    @property
    def total_length_m(self) -> np.ndarray:
        return np.abs(self.length_m).sum(axis=1)


@dataclass(frozen=True)
class PathSamples:
    """A chain of Reeds-Shepp paths sampled at most ``ds_m`` apart along the path.

    Samples include every segment end, so each interval between consecutive samples lies on one
    segment (constant curvature, one gear). ``heading_rad`` is continuous (unwrapped).
    ``kappa_abs_per_m`` is the largest |curvature| of the segments touching the sample (both
    segments at a join), so a speed limit applied at samples holds on the whole path.
    ``interval_m`` (n-1,) is the arc length of each interval, ``curvature_per_m`` (n-1,) its
    signed curvature (positive turning left), ``gear`` (n-1,) its direction (+1 forward,
    -1 reverse); ``stop`` (n,) marks the path ends and the cusps.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray
    kappa_abs_per_m: np.ndarray
    interval_m: np.ndarray
    curvature_per_m: np.ndarray
    gear: np.ndarray
    stop: np.ndarray

    @property
    def length_m(self) -> float:
        return float(self.interval_m.sum())


def _mod2pi(angle: np.ndarray) -> np.ndarray:
    """Wrap to [-pi, pi)."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def relative_poses(start_poses: np.ndarray, end_poses: np.ndarray) -> np.ndarray:
    """End poses (N, 3) expressed in the frames of the start poses (N, 3)."""
    dx = end_poses[:, 0] - start_poses[:, 0]
    dy = end_poses[:, 1] - start_poses[:, 1]
    c, s = np.cos(start_poses[:, 2]), np.sin(start_poses[:, 2])
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy,
                            _mod2pi(end_poses[:, 2] - start_poses[:, 2])])


def shortest_paths(start_poses: np.ndarray, end_poses: np.ndarray, radius_m: float) -> ReedsSheppPaths:
    """Shortest Reeds-Shepp path from each start pose to the matching end pose.

    ``start_poses``, ``end_poses``: (N, 3) arrays of (x_m, y_m, heading_rad); ``radius_m`` > 0.
    Complexity O(N) numpy work (44 candidate words). Ties are broken by candidate order, so the
    result is deterministic.
    """
    start_poses = np.asarray(start_poses, dtype=float).reshape(-1, 3)
    end_poses = np.asarray(end_poses, dtype=float).reshape(-1, 3)
    if start_poses.shape != end_poses.shape:
        raise ValueError(f"start and end poses differ in shape: {start_poses.shape} vs {end_poses.shape}")
    if not radius_m > 0.0:
        raise ValueError(f"turning radius must be positive, got {radius_m}")
    from simulation.kernels.reeds_shepp import shortest_paths as kernel
    steer, length_m, ok = kernel(np.ascontiguousarray(start_poses), np.ascontiguousarray(end_poses), float(radius_m))
    if not ok:
        raise ValueError("no Reeds-Shepp word matched a pose pair (non-finite pose?)")
    return ReedsSheppPaths(steer=steer, length_m=length_m)


def advance(poses: np.ndarray, curvature_per_m: np.ndarray, signed_length_m: np.ndarray) -> np.ndarray:
    """Poses (N, 3) after driving a signed length along constant curvature (exact, vectorised).

    Uses the chord form: displacement = length * sinc(dtheta / 2) in direction theta + dtheta / 2,
    which is regular at zero curvature.
    """
    dtheta = curvature_per_m * signed_length_m
    chord = signed_length_m * np.sinc(dtheta / (2.0 * np.pi))
    mid = poses[:, 2] + 0.5 * dtheta
    return np.column_stack([poses[:, 0] + chord * np.cos(mid), poses[:, 1] + chord * np.sin(mid),
                            poses[:, 2] + dtheta])


def path_end_poses(start_poses: np.ndarray, paths: ReedsSheppPaths, radius_m: float) -> np.ndarray:
    """Where each path ends (headings unwrapped): for tests and callers that chain paths."""
    poses = np.asarray(start_poses, dtype=float).reshape(-1, 3)
    for k in range(MAX_SEGMENTS):
        poses = advance(poses, paths.steer[:, k] / radius_m, paths.length_m[:, k])
    return poses


def sample_chain(poses: np.ndarray, radius_m: float, ds_m: float) -> PathSamples:
    """Join consecutive poses (K, 3) by shortest Reeds-Shepp paths and sample the chain.

    Every segment longer than 1 um (``ZERO_LENGTH_M`` of the kernel) is split into equal intervals, as few as keep
    them <= ds_m long and <= pi/2 of turn, and at least two (so a segment between two cusps has
    an interior sample where the robot moves); shorter segments are dropped. A cusp is a sample where the gear changes.
    Complexity O(K + L / ds_m) for a chain of length L. K >= 2.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if len(poses) < 2:
        raise ValueError(f"a chain needs at least two poses, got {len(poses)}")
    if not ds_m > 0.0:
        raise ValueError(f"sample spacing must be positive, got {ds_m}")
    from simulation.kernels.reeds_shepp import sample_chain as kernel
    x_m, y_m, heading_rad, kappa, interval_m, curvature, gear, stop, status = kernel(
        np.ascontiguousarray(poses), float(radius_m), float(ds_m))
    if status == 1:
        raise ValueError("no Reeds-Shepp word matched a pose pair (non-finite pose?)")
    if status == 2:
        raise ValueError("all consecutive poses coincide; nothing to sample")
    return PathSamples(x_m=x_m, y_m=y_m, heading_rad=heading_rad, kappa_abs_per_m=kappa, interval_m=interval_m,
                       curvature_per_m=curvature, gear=gear, stop=stop)


def insert_samples(path: PathSamples, interval_index: np.ndarray, offset_m: np.ndarray) -> PathSamples:
    """``path`` with extra samples at ``offset_m`` into the intervals ``interval_index``.

    Both arrays (m,) sorted by position along the path, with 0 < offset < interval length.
    The new samples lie exactly on the interval's arc; they are not stops. O(n + m).
    """
    interval_index = np.asarray(interval_index, dtype=np.int64)
    offset_m = np.asarray(offset_m, dtype=float)
    if len(interval_index) == 0:
        return path
    from simulation.kernels.reeds_shepp import insert_samples as kernel
    arrays = kernel(path.x_m, path.y_m, path.heading_rad, path.kappa_abs_per_m, path.interval_m, path.curvature_per_m,
                    path.gear, path.stop, np.ascontiguousarray(interval_index), np.ascontiguousarray(offset_m))
    return PathSamples(*arrays)
