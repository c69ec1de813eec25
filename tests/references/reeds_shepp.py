"""Reference of simulation.kernels.reeds_shepp (the Reeds-Shepp word search, chain sampling and
sample insertion behind simulation.reeds_shepp): the readable statement of the algorithm, as a
numpy array program over all pose pairs at once, which the kernels must equal bit for bit.

The candidate words of Reeds and Shepp (1990) are 8 base words (their formula numbers in the
comments), read forwards (and backwards where that is a distinct family), time-flipped and
reflected: 44 in all; the shortest valid word wins, ties to the first in this order.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

from simulation.reeds_shepp import PathSamples, ReedsSheppPaths, _mod2pi, advance, relative_poses
from tests.references import libm

MAX_SEGMENTS = 5
LEFT, STRAIGHT, RIGHT = 1, 0, -1
_HALF_PI = 0.5 * np.pi
_SIGN_TOL = 1e-10
ZERO_LENGTH_M = 1e-6


def _polar(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.hypot(x, y), libm.arctan2(y, x)


def _tau_omega(u, v, xi, eta, phi):
    """Auxiliary angles of the C C|C C words (Reeds-Shepp 8.7, 8.8)."""
    delta = _mod2pi(u - v)
    a = np.sin(u) - np.sin(delta)
    b = np.cos(u) - np.cos(delta) - 1.0
    t1 = libm.arctan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (np.cos(delta) - np.cos(v) - np.cos(u)) + 3.0
    tau = np.where(t2 < 0.0, _mod2pi(t1 + np.pi), _mod2pi(t1))
    omega = _mod2pi(tau - u + v - phi)
    return tau, omega


# Base words. Each takes a relative goal (x, y, phi) in units of r and returns
# (valid mask, segment lengths, steering signs); lengths are signed arc lengths in units of r.
Word = tuple[np.ndarray, list[np.ndarray], tuple[int, ...]]


def _lsl(x, y, phi) -> Word:  # 8.1  L+ S+ L+
    u, t = _polar(x - np.sin(phi), y - 1.0 + np.cos(phi))
    v = _mod2pi(phi - t)
    return (t >= -_SIGN_TOL) & (v >= -_SIGN_TOL), [t, u, v], (LEFT, STRAIGHT, LEFT)


def _lsr(x, y, phi) -> Word:  # 8.2  L+ S+ R+
    rho, t1 = _polar(x + np.sin(phi), y - 1.0 - np.cos(phi))
    rho_sq = rho * rho
    u = np.sqrt(np.maximum(rho_sq - 4.0, 0.0))
    t = _mod2pi(t1 + libm.arctan2(2.0, u))
    v = _mod2pi(t - phi)
    valid = (rho_sq >= 4.0) & (t >= -_SIGN_TOL) & (v >= -_SIGN_TOL)
    return valid, [t, u, v], (LEFT, STRAIGHT, RIGHT)


def _lrl(x, y, phi) -> Word:  # 8.3  L+ R- L
    rho, theta = _polar(x - np.sin(phi), y - 1.0 + np.cos(phi))
    u = -2.0 * libm.arcsin(np.minimum(rho / 4.0, 1.0))
    t = _mod2pi(theta + 0.5 * u + np.pi)
    v = _mod2pi(phi - t + u)
    valid = (rho <= 4.0) & (t >= -_SIGN_TOL) & (u <= _SIGN_TOL)
    return valid, [t, u, v], (LEFT, RIGHT, LEFT)


def _lrlr_cusp_middle(x, y, phi) -> Word:  # 8.7  L+ R+ L- R-
    xi, eta = x + np.sin(phi), y - 1.0 - np.cos(phi)
    rho = 0.25 * (2.0 + np.hypot(xi, eta))
    u = libm.arccos(np.minimum(rho, 1.0))
    t, v = _tau_omega(u, -u, xi, eta, phi)
    valid = (rho <= 1.0) & (t >= -_SIGN_TOL) & (v <= _SIGN_TOL)
    return valid, [t, u, -u, v], (LEFT, RIGHT, LEFT, RIGHT)


def _lrlr_two_cusps(x, y, phi) -> Word:  # 8.8  L+ R- L- R+
    xi, eta = x + np.sin(phi), y - 1.0 - np.cos(phi)
    rho = (20.0 - xi * xi - eta * eta) / 16.0
    u = -libm.arccos(np.clip(rho, -1.0, 1.0))
    t, v = _tau_omega(u, u, xi, eta, phi)
    valid = (rho >= 0.0) & (rho <= 1.0) & (u >= -_HALF_PI) & (t >= -_SIGN_TOL) & (v >= -_SIGN_TOL)
    return valid, [t, u, u, v], (LEFT, RIGHT, LEFT, RIGHT)


def _lrsl(x, y, phi) -> Word:  # 8.9  L+ R-(pi/2) S- L-
    rho, theta = _polar(x - np.sin(phi), y - 1.0 + np.cos(phi))
    r = np.sqrt(np.maximum(rho * rho - 4.0, 0.0))
    u = 2.0 - r
    t = _mod2pi(theta + libm.arctan2(r, -2.0))
    v = _mod2pi(phi - _HALF_PI - t)
    valid = (rho >= 2.0) & (t >= -_SIGN_TOL) & (u <= _SIGN_TOL) & (v <= _SIGN_TOL)
    return valid, [t, np.full_like(t, -_HALF_PI), u, v], (LEFT, RIGHT, STRAIGHT, LEFT)


def _lrsr(x, y, phi) -> Word:  # 8.10  L+ R-(pi/2) S- R-
    rho, theta = _polar(-(y - 1.0 - np.cos(phi)), x + np.sin(phi))
    t = theta
    u = 2.0 - rho
    v = _mod2pi(t + _HALF_PI - phi)
    valid = (rho >= 2.0) & (t >= -_SIGN_TOL) & (u <= _SIGN_TOL) & (v <= _SIGN_TOL)
    return valid, [t, np.full_like(t, -_HALF_PI), u, v], (LEFT, RIGHT, STRAIGHT, RIGHT)


def _lrslr(x, y, phi) -> Word:  # 8.11  L+ R-(pi/2) S- L-(pi/2) R+
    xi, eta = x + np.sin(phi), y - 1.0 - np.cos(phi)
    rho, _ = _polar(xi, eta)
    u = 4.0 - np.sqrt(np.maximum(rho * rho - 4.0, 0.0))
    t = _mod2pi(libm.arctan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
    v = _mod2pi(t - phi)
    valid = (rho >= 2.0) & (u <= _SIGN_TOL) & (t >= -_SIGN_TOL) & (v >= -_SIGN_TOL)
    quarter = np.full_like(t, -_HALF_PI)
    return valid, [t, quarter, u, quarter, v], (LEFT, RIGHT, STRAIGHT, LEFT, RIGHT)


# (base word, whether its reversed reading is a distinct family)
_BASE_WORDS: tuple[tuple[Callable[..., Word], bool], ...] = (
    (_lsl, False), (_lsr, False), (_lrl, True), (_lrlr_cusp_middle, False),
    (_lrlr_two_cusps, False), (_lrsl, True), (_lrsr, True), (_lrslr, False),
)


def _all_words(x, y, phi) -> Iterator[Word]:
    """Every candidate word for the relative goals (x, y, phi) (units of r): 44 families."""
    x_back = x * np.cos(phi) + y * np.sin(phi)
    y_back = x * np.sin(phi) - y * np.cos(phi)
    for base, has_backwards in _BASE_WORDS:
        readings = [(x, y, False)] + ([(x_back, y_back, True)] if has_backwards else [])
        for gx, gy, backwards in readings:
            for timeflip in (False, True):
                for reflect in (False, True):
                    sx = -gx if timeflip else gx
                    sy = -gy if reflect else gy
                    sphi = phi if timeflip == reflect else -phi
                    valid, lengths, steer = base(sx, sy, sphi)
                    if timeflip:
                        lengths = [-length for length in lengths]
                    if reflect:
                        steer = tuple(-s for s in steer)
                    if backwards:
                        lengths, steer = lengths[::-1], steer[::-1]
                    yield valid, lengths, steer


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
    n = len(start_poses)
    rel = relative_poses(start_poses, end_poses)
    x, y, phi = rel[:, 0] / radius_m, rel[:, 1] / radius_m, rel[:, 2]
    best_length = np.full(n, np.inf)
    best_steer = np.zeros((n, MAX_SEGMENTS), dtype=np.int8)
    best_lengths = np.zeros((n, MAX_SEGMENTS))
    for valid, lengths, steer in _all_words(x, y, phi):
        stacked = np.zeros((n, MAX_SEGMENTS))
        stacked[:, : len(lengths)] = np.column_stack(lengths)
        total = np.abs(stacked).sum(axis=1)
        better = valid & (total < best_length)
        if better.any():
            best_length[better] = total[better]
            best_lengths[better] = stacked[better]
            best_steer[better] = steer + (STRAIGHT,) * (MAX_SEGMENTS - len(steer))
    if not np.isfinite(best_length).all():
        raise ValueError("no Reeds-Shepp word matched a pose pair (non-finite pose?)")
    return ReedsSheppPaths(steer=best_steer, length_m=best_lengths * radius_m)


def sample_chain(poses: np.ndarray, radius_m: float, ds_m: float) -> PathSamples:
    """Join consecutive poses (K, 3) by shortest Reeds-Shepp paths and sample the chain.

    Every segment longer than ``ZERO_LENGTH_M`` is split into equal intervals, as few as keep
    them <= ds_m long and <= pi/2 of turn, and at least two (so a segment between two cusps has
    an interior sample where the robot moves); shorter segments are dropped. A cusp is a sample where the gear changes.
    Complexity O(K + L / ds_m) for a chain of length L. K >= 2.
    """
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    if len(poses) < 2:
        raise ValueError(f"a chain needs at least two poses, got {len(poses)}")
    if not ds_m > 0.0:
        raise ValueError(f"sample spacing must be positive, got {ds_m}")
    paths = shortest_paths(poses[:-1], poses[1:], radius_m)
    curvature = paths.steer / radius_m

    # Start pose of every segment slot; headings made continuous across waypoints by adding the
    # whole turns that separate each path's end heading from the next pose's wrapped heading.
    turn = (curvature * paths.length_m).sum(axis=1)
    whole_turns = np.round((poses[:-1, 2] + turn - poses[1:, 2]) / (2.0 * np.pi))
    heading0 = poses[:-1, 2] + 2.0 * np.pi * np.concatenate([[0.0], np.cumsum(whole_turns)[:-1]])
    slot_start = np.empty((*paths.length_m.shape, 3))
    current = np.column_stack([poses[:-1, :2], heading0])
    for k in range(MAX_SEGMENTS):
        slot_start[:, k] = current
        current = advance(current, curvature[:, k], paths.length_m[:, k])

    keep = np.abs(paths.length_m) > ZERO_LENGTH_M  # row-major order = driving order
    seg_start = slot_start[keep]
    seg_length = paths.length_m[keep]
    seg_curv = curvature[keep]
    if len(seg_length) == 0:
        raise ValueError("all consecutive poses coincide; nothing to sample")
    n_int = np.maximum(np.ceil(np.abs(seg_length) / ds_m - 1e-12),
                       np.ceil(np.abs(seg_length * seg_curv) / _HALF_PI - 1e-12))
    n_int = np.maximum(2, n_int).astype(np.int64)
    seg_of = np.repeat(np.arange(len(seg_length)), n_int)
    first = np.concatenate([[0], np.cumsum(n_int)[:-1]])
    frac = (np.arange(len(seg_of)) - first[seg_of]) / n_int[seg_of]
    sampled = advance(seg_start[seg_of], seg_curv[seg_of], frac * seg_length[seg_of])
    end = advance(seg_start[-1:], seg_curv[-1:], seg_length[-1:])
    sampled = np.vstack([sampled, end])

    gear_seg = np.sign(seg_length)
    kappa_abs = np.abs(seg_curv)
    kappa_samples = np.append(kappa_abs[seg_of], kappa_abs[-1])
    kappa_samples[first[1:]] = np.maximum(kappa_abs[1:], kappa_abs[:-1])
    stop = np.zeros(len(sampled), dtype=bool)
    stop[[0, -1]] = True
    stop[first[1:][gear_seg[1:] != gear_seg[:-1]]] = True
    return PathSamples(
        x_m=sampled[:, 0], y_m=sampled[:, 1], heading_rad=sampled[:, 2],
        kappa_abs_per_m=kappa_samples,
        interval_m=(np.abs(seg_length) / n_int)[seg_of],
        curvature_per_m=seg_curv[seg_of],
        gear=gear_seg[seg_of].astype(np.int8),
        stop=stop,
    )


def insert_samples(path: PathSamples, interval_index: np.ndarray, offset_m: np.ndarray) -> PathSamples:
    """``path`` with extra samples at ``offset_m`` into the intervals ``interval_index``.

    Both arrays (m,) sorted by position along the path, with 0 < offset < interval length.
    The new samples lie exactly on the interval's arc; they are not stops. O(n + m).
    """
    interval_index = np.asarray(interval_index, dtype=np.int64)
    offset_m = np.asarray(offset_m, dtype=float)
    if len(interval_index) == 0:
        return path
    at = interval_index + 1
    start = np.column_stack([path.x_m[interval_index], path.y_m[interval_index],
                             path.heading_rad[interval_index]])
    curvature = path.curvature_per_m[interval_index]
    new = advance(start, curvature, path.gear[interval_index] * offset_m)
    # Offsets within the owning interval, measured locally (not from cumulative arc length,
    # which would lose short intervals far along the path to round-off).
    local_m = np.insert(np.zeros(len(path.x_m)), at, offset_m)
    owner = np.insert(np.arange(len(path.x_m)), at, interval_index)[:-1]
    next_is_new = np.insert(np.zeros(len(path.x_m), dtype=bool), at, True)[1:]
    end_m = np.where(next_is_new, local_m[1:], path.interval_m[owner])
    return PathSamples(
        x_m=np.insert(path.x_m, at, new[:, 0]), y_m=np.insert(path.y_m, at, new[:, 1]),
        heading_rad=np.insert(path.heading_rad, at, new[:, 2]),
        kappa_abs_per_m=np.insert(path.kappa_abs_per_m, at, np.abs(curvature)),
        interval_m=end_m - local_m[:-1],
        curvature_per_m=np.insert(path.curvature_per_m, at, curvature),
        gear=np.insert(path.gear, at, path.gear[interval_index]),
        stop=np.insert(path.stop, at, False),
    )
