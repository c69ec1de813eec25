"""Coverage and detection scoring of a fleet's trajectories (paper Section 6, "Coverage and
Detection Models", ``subsec:coverage_detection_models``).

Coverage ``m_c``: the fraction of the map covered by the union of sensing disks swept along
all trajectories; on a polygon map, of its free area (boundary minus holes: the raster cells
whose centres lie there; no-go zones still count, they are area to cover). We score it for
every time at once through a *first-visit-time raster*: for each cell centre, the earliest
time any robot's disk contains it (inf if never). The covered
fraction at time t is then the share of cells whose first visit is <= t.

Detection ``m_delta``: a robot at distance d with speed |v| from a target has the rate
``lambda = lambda_base * exp(-d^2 / (2 sigma_d^2)) * 1{d <= r_s} * exp(-beta_v |v|)``; the
exposure ``E = int lambda dt`` adds over robots, ``P_hit = 1 - exp(-sum E)``, and a target counts
as detected when ``P_hit >= delta``, i.e. ``sum E >= -ln(1 - delta)``.

Between two trajectory samples the robot is taken to move on the straight chord, with time
linear in distance along it (the executor samples at most ~1 m apart, so the chord and the
linear-time assumptions err by less than one sample interval).

The result is an :class:`Evaluation`: a small serialisable value holding the coverage-time
curve on a 0.001 fraction grid and the per-target cumulative exposure on a time grid, enough
to answer "time to reach coverage f" and "time to detect k targets with confidence delta"
without re-simulating.

Example
-------
>>> import numpy as np
>>> from simulation.model import MapSpec, Trajectory
>>> from milpdesign.model.catalog import load_catalog
>>> robot = load_catalog().robot_spec  # (type, variant) -> RobotSpec
>>> world = MapSpec("strip", 100.0, 40.0, targets_xy=((50.0, 20.0),))
>>> x = np.arange(0.0, 101.0)
>>> traj = Trajectory(x / 10.0, x, np.full_like(x, 20.0), 0 * x, 0 * x + 10.0, 0 * x, 0 * x)
>>> ev = evaluate(world, [robot("aerial_m", "V1")], [traj])
>>> round(ev.final_coverage, 2), ev.time_to_detect_s(1, 0.5) < 10.0
(0.6, True)
"""
from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from simulation.geometry import cell_centre_mask, free_area
from simulation.model import MapSpec, RobotSpec, Trajectory

COVERAGE_GRID_STEPS = 1000  # coverage fractions 0.000, 0.001, ..., 1.000

# A cell centre is allowed to be missed only if it lies within this fraction of a cell of the
# swath boundary (the sagitta between two consecutive sample disks); samples are densified until so.
_SWATH_TOLERANCE_CELLS = 0.01

# Samples are merged on straight runs only where linear timing errs by at most this much.
_THIN_TIME_TOLERANCE_S = 1e-3

# Target x sample entries processed per block in the exposure integration (bounds memory to a few MB).
_CHUNK_ENTRIES = 250_000


# --------------------------------------------------------------------------------------------
# Raster geometry
# --------------------------------------------------------------------------------------------
def raster_shape(world: MapSpec, cell_m: float) -> tuple[int, int, float, float]:
    """(n_rows, n_cols, cell_height_m, cell_width_m) of the coverage raster.

    The map is split into ``ceil(side / cell_m)`` equal cells per side, so cells tile the map
    exactly and are at most ``cell_m`` wide (equal to ``cell_m`` when it divides the side).
    Row ``j`` spans ``y in [j ch, (j+1) ch]``, column ``i`` spans ``x in [i cw, (i+1) cw]``.
    """
    if not (cell_m > 0 and math.isfinite(cell_m)):
        raise ValueError(f"cell_m must be positive and finite, got {cell_m}")
    if not (world.width_m > 0 and world.height_m > 0):
        raise ValueError(f"map {world.name!r} must have positive width and height")
    n_cols = max(1, math.ceil(world.width_m / cell_m - 1e-9))
    n_rows = max(1, math.ceil(world.height_m / cell_m - 1e-9))
    return n_rows, n_cols, world.height_m / n_rows, world.width_m / n_cols


@functools.lru_cache(maxsize=32)
def free_cell_mask(world: MapSpec, cell_m: float) -> np.ndarray:
    """Boolean raster (see :func:`raster_shape`): True where the cell centre lies in the map's
    free area (boundary minus holes). Coverage on a polygon map is the covered share of these
    cells; on a rectangle every cell is free. Cached per map and cell size, read-only: a polygon
    map's 80,000 point-in-polygon tests cost more than the rest of an evaluation."""
    n_rows, n_cols, ch, cw = raster_shape(world, cell_m)
    if world.is_rectangle:
        mask = np.ones((n_rows, n_cols), bool)
    else:
        mask = cell_centre_mask(free_area(world), n_rows, n_cols, ch, cw)
        if not mask.any():
            raise ValueError(f"map {world.name!r}: no raster cell centre of {cell_m} m lies in the free area")
    mask.flags.writeable = False
    return mask


def _validate_trajectory(traj: Trajectory, index: int) -> None:
    n = len(traj.t_s)
    if n == 0:
        raise ValueError(f"trajectory {index} has no samples")
    for name in ("x_m", "y_m", "v_mps"):
        if len(getattr(traj, name)) != n:
            raise ValueError(f"trajectory {index}: {name} has length {len(getattr(traj, name))}, t_s has {n}")
    t_s = np.asarray(traj.t_s, float)  # array methods, not np.all/np.any: this runs twice per robot and run
    if not (np.isfinite(t_s).all() and np.isfinite(traj.x_m).all() and np.isfinite(traj.y_m).all()):
        raise ValueError(f"trajectory {index} has non-finite times or positions")
    if (t_s[1:] < t_s[:-1]).any():
        raise ValueError(f"trajectory {index}: t_s is not non-decreasing")


def _radii_array(trajectories: Sequence[Trajectory], sensing_radii_m: Sequence[float]) -> np.ndarray:
    radii = np.asarray(sensing_radii_m, float).reshape(-1)
    if len(radii) != len(trajectories):
        raise ValueError(f"{len(radii)} sensing radii for {len(trajectories)} trajectories")
    if np.any(~np.isfinite(radii)) or np.any(radii < 0):
        raise ValueError(f"sensing radii must be finite and >= 0, got {radii.tolist()}")
    return radii


def _validate_radii(trajectories: Sequence[Trajectory], sensing_radii_m: Sequence[float]) -> np.ndarray:
    radii = _radii_array(trajectories, sensing_radii_m)
    for index, traj in enumerate(trajectories):
        _validate_trajectory(traj, index)
    return radii


def first_visit_times_s(world: MapSpec, trajectories: Sequence[Trajectory],
                        sensing_radii_m: Sequence[float], cell_m: float = 2.0) -> np.ndarray:
    """Earliest time any robot's sensing disk contains each cell centre; shape (n_rows, n_cols).

    ``out[j, i]`` is for the cell centre ``((i + 0.5) cw, (j + 0.5) ch)`` (see
    :func:`raster_shape`); ``inf`` where never covered. Exact at raster resolution: the path is
    resampled so consecutive samples are at most ``sqrt(8 r tol)`` apart (tol = 0.01 cell;
    densified on long chords, thinned on straight runs within tol of the original), so
    a centre inside the swept swath of a chord is missed only within ``tol`` of the swath edge;
    the first entry time is solved exactly on the chord where the centre first enters
    (``|p0 + s (p1 - p0) - c| = r``, time linear in ``s``).

    One compiled kernel, :func:`simulation.kernels.raster.fleet_first_visit`, checks, resamples and
    sweeps every robot (crescents of consecutive disks, row by row, then the entry time on the
    chord). Complexity: O(sum_r n_r * r / cell + cells) per run, n_r the samples of robot r.

    >>> from simulation.model import MapSpec, Trajectory
    >>> import numpy as np
    >>> z = np.zeros(1)
    >>> first_visit_times_s(MapSpec("m", 10.0, 10.0), [Trajectory(z, z + 5, z + 5, z, z, z, z)], [2.0],
    ...                     cell_m=2.0).round(1)[1:4, 1:4]
    array([[inf,  0., inf],
           [ 0.,  0.,  0.],
           [inf,  0., inf]])
    """
    from simulation.kernels.raster import fleet_first_visit  # numba: loaded only by runs that score coverage

    radii = _radii_array(trajectories, sensing_radii_m)
    n_rows, n_cols, ch, cw = raster_shape(world, cell_m)
    lengths = [len(traj.t_s) for traj in trajectories]
    bad = 0 in lengths or any(len(traj.x_m) != n or len(traj.y_m) != n or len(traj.v_mps) != n
                              for traj, n in zip(trajectories, lengths))
    if not bad:  # one kernel call per run: it checks the samples, resamples and sweeps every robot
        starts = np.zeros(len(trajectories) + 1, np.int64)
        np.cumsum(lengths, out=starts[1:])
        t_s, x_m, y_m = (np.concatenate([np.empty(0)] + [np.asarray(getattr(traj, name), float)
                                                         for traj in trajectories])
                         for name in ("t_s", "x_m", "y_m"))
        best, bad_index = fleet_first_visit(t_s, x_m, y_m, starts, radii, _SWATH_TOLERANCE_CELLS * min(ch, cw),
                                            _THIN_TIME_TOLERANCE_S, n_rows, n_cols, ch, cw)
    if bad or bad_index >= 0:
        for index, traj in enumerate(trajectories):  # raises the error of the first invalid one
            _validate_trajectory(traj, index)
        raise AssertionError("the raster kernel rejected trajectories that _validate_trajectory accepts")
    return best.reshape(n_rows, n_cols)


def coverage_curve(first_visit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The covered fraction as a step function of time.

    Returns ``(t_s, fraction)``: sorted finite first-visit times and ``fraction[i] = (i+1)/n_cells``,
    the covered fraction from ``t_s[i]`` on. O(cells log cells).

    >>> coverage_curve(np.array([[3.0, np.inf], [1.0, 2.0]]))
    (array([1., 2., 3.]), array([0.25, 0.5 , 0.75]))
    """
    flat = np.asarray(first_visit, float).ravel()
    if flat.size == 0:
        raise ValueError("first_visit raster is empty")
    t_s = np.sort(flat[np.isfinite(flat)])
    return t_s, np.arange(1, len(t_s) + 1) / flat.size


def exact_coverage_fraction(world: MapSpec, trajectories: Sequence[Trajectory],
                            sensing_radii_m: Sequence[float], quad_segs: int = 32) -> float:
    """Final coverage from polygons: area(free & union of buffered paths) / area(free), where
    free is the map's area to cover (:func:`simulation.geometry.free_area`).

    The reference for the raster (final coverage only, no times). Circles are polygons with
    ``4 quad_segs`` sides, which underestimates each disk cap by about
    ``(2 pi^2 / 3) / (4 quad_segs)^2`` (0.04 % at 32). Cost is dominated by buffering and the
    union: 0.1-2x the time of :func:`evaluate` in benchmarks/bench_evaluator.py.
    """
    radii = _validate_radii(trajectories, sensing_radii_m)
    area = free_area(world)  # the rectangle, or the boundary polygon minus its holes
    swaths = []
    for traj, radius_m in zip(trajectories, radii):
        xy = np.column_stack([traj.x_m, traj.y_m]).astype(float)
        keep = np.ones(len(xy), bool)
        keep[1:] = np.any(np.diff(xy, axis=0) != 0, axis=1)  # repeated points make degenerate lines
        xy = xy[keep]
        path = shapely.Point(xy[0]) if len(xy) == 1 else shapely.LineString(xy)
        if radius_m > 0:
            swaths.append(shapely.buffer(path, radius_m, quad_segs=quad_segs))
    if not swaths:
        return 0.0
    return float(shapely.intersection(shapely.union_all(swaths), area).area / area.area)


# --------------------------------------------------------------------------------------------
# Detection
# --------------------------------------------------------------------------------------------
def _robot_cumulative_exposure(targets_xy: np.ndarray, robot: RobotSpec, traj: Trajectory) -> np.ndarray:
    """Cumulative exposure of each target at each sample of one trajectory, shape (n_targets, n).

    Trapezoid in time of ``lambda`` at the samples. The indicator ``1{d <= r_s}`` makes
    ``lambda`` jump at the disk edge; on a chord that crosses it we integrate only the inside
    part, up to the crossing point (solved on the chord, where ``lambda`` takes its edge value),
    rather than averaging across the jump.
    """
    from simulation.kernels.numeric import exp  # the C library's exp on every CPU (numba: loaded only here)

    t_s = np.asarray(traj.t_s, float)
    x_m = np.asarray(traj.x_m, float)
    y_m = np.asarray(traj.y_m, float)
    g = exp(np.ascontiguousarray(-robot.beta_v_s_per_m * np.abs(np.asarray(traj.v_mps, float))))
    r_s, sigma = robot.sensing_radius_m, robot.sigma_d_m
    wx = x_m[None, :] - targets_xy[:, :1]
    wy = y_m[None, :] - targets_xy[:, 1:]
    d2 = wx * wx + wy * wy
    inside = d2 <= r_s * r_s
    lam = np.zeros_like(d2)
    lam[inside] = robot.lambda_base_per_s * exp(-d2[inside] / (2 * sigma * sigma)) * g[np.nonzero(inside)[1]]
    dt = np.diff(t_s)[None, :]
    steps = 0.5 * (lam[:, :-1] + lam[:, 1:]) * dt
    a_in, b_in = inside[:, :-1], inside[:, 1:]
    cross = a_in != b_in
    if np.any(cross):
        tgt, seg = np.nonzero(cross)
        # chord from the inside end (p) towards the outside end (q); exit at s in [0, 1]
        p_in = a_in[tgt, seg]
        pk = np.where(p_in, seg, seg + 1)
        qk = np.where(p_in, seg + 1, seg)
        px, py = wx[tgt, pk], wy[tgt, pk]
        ux, uy = wx[tgt, qk] - px, wy[tgt, qk] - py
        uu = ux * ux + uy * uy
        pu = px * ux + py * uy
        disc = np.maximum(pu * pu - uu * (px * px + py * py - r_s * r_s), 0.0)
        s = np.clip((-pu + np.sqrt(disc)) / np.where(uu > 0, uu, 1.0), 0.0, 1.0)
        g_edge = g[pk] + s * (g[qk] - g[pk])
        lam_edge = robot.lambda_base_per_s * math.exp(-r_s * r_s / (2 * sigma * sigma)) * g_edge
        steps[tgt, seg] = 0.5 * (lam[tgt, pk] + lam_edge) * s * dt[0, seg]
    out = np.zeros_like(lam)
    np.cumsum(steps, axis=1, out=out[:, 1:])
    return out


def exposure_curves(targets_xy, robots: Sequence[RobotSpec], trajectories: Sequence[Trajectory],
                    t_grid_s: np.ndarray) -> np.ndarray:
    """Fleet cumulative exposure ``sum_r E_r(x_i, t)`` of each target at each grid time.

    Shape (n_targets, len(t_grid_s)). Each robot is integrated on its own samples
    (see :func:`_robot_cumulative_exposure`) and its cumulative exposure is interpolated
    linearly to the grid; before its first sample it is 0, after its last it stays at its
    total (the robot has finished). Complexity O(n_targets * sum_r n_r + n_targets * n_grid).

    >>> from simulation.model import Trajectory
    >>> from milpdesign.model.catalog import load_catalog
    >>> robot = load_catalog().robot_spec  # (type, variant) -> RobotSpec
    >>> t = np.array([0.0, 10.0]); z = np.zeros(2)
    >>> exposure_curves([(0.0, 0.0)], [robot("ground", "V1")], [Trajectory(t, z, z, z, z, z, z)],
    ...                 np.array([0.0, 5.0, 20.0])).round(3)
    array([[0.  , 4.95, 9.9 ]])
    """
    targets = np.asarray(targets_xy, float).reshape(-1, 2)
    t_grid = np.asarray(t_grid_s, float)
    if len(robots) != len(trajectories):
        raise ValueError(f"{len(robots)} robots but {len(trajectories)} trajectories")
    if t_grid.ndim != 1 or np.any(np.diff(t_grid) < 0):
        raise ValueError("t_grid_s must be a 1-D non-decreasing array")
    for index, (robot, traj) in enumerate(zip(robots, trajectories)):
        _validate_trajectory(traj, index)
        if not (robot.sigma_d_m > 0 and robot.sensing_radius_m >= 0 and robot.lambda_base_per_s >= 0
                and robot.beta_v_s_per_m >= 0):
            raise ValueError(f"robot {index} ({robot.label}): need sigma_d_m > 0 and r_s, lambda_base, beta_v >= 0")
    total = np.zeros((len(targets), len(t_grid)))
    for robot, traj in zip(robots, trajectories):
        t_s = np.asarray(traj.t_s, float)
        block = max(1, _CHUNK_ENTRIES // len(t_s))  # targets per block, to bound memory
        for b0 in range(0, len(targets), block):
            cumulative = _robot_cumulative_exposure(targets[b0:b0 + block], robot, traj)
            for i, row in enumerate(cumulative, start=b0):
                total[i] += np.interp(t_grid, t_s, row, left=0.0, right=row[-1])
    return total


def _required_exposure(delta: float) -> float:
    if not 0.0 < delta < 1.0:
        raise ValueError(f"delta must be in (0, 1), got {delta}")
    return -math.log1p(-delta)


# --------------------------------------------------------------------------------------------
# Summary value
# --------------------------------------------------------------------------------------------
def _encode(values: np.ndarray) -> list:
    """JSON-safe list: +inf becomes the string "inf" (JSON has no infinity)."""
    return [v if math.isfinite(v) else "inf" for v in np.asarray(values, float).ravel().tolist()]


def _decode(values: list) -> np.ndarray:
    return np.array([math.inf if v == "inf" else float(v) for v in values], float)


@dataclass
class Evaluation:
    """What later queries need from one simulated run, without re-simulating.

    ``coverage_times_s[i]`` is the earliest time the covered fraction reaches
    ``coverage_fractions[i] = i / 1000`` (inf if never), ``final_coverage`` the raster coverage
    at the end; ``exposure[i, j]`` the fleet cumulative exposure of target ``i`` at
    ``exposure_t_s[j]`` (targets in map order).
    """

    coverage_fractions: np.ndarray
    coverage_times_s: np.ndarray
    final_coverage: float
    exposure_t_s: np.ndarray
    exposure: np.ndarray

    def time_to_coverage_s(self, fraction: float) -> float:
        """Earliest time the covered fraction is >= ``fraction``.

        Exact at raster resolution for fractions on the 0.001 grid; other fractions are rounded
        up to the next grid value (a conservative, never-early answer). O(1).
        """
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"fraction must be in [0, 1], got {fraction}")
        steps = len(self.coverage_fractions) - 1
        index = min(steps, math.ceil(fraction * steps - 1e-9))
        return float(self.coverage_times_s[index])

    def detected_counts(self, delta: float) -> np.ndarray:
        """Number of targets with ``P_hit >= delta`` at each ``exposure_t_s``. O(targets * grid)."""
        return np.count_nonzero(self.exposure >= _required_exposure(delta), axis=0)

    def time_to_detect_s(self, k: int, delta: float) -> float:
        """Minimal time at which at least ``k`` targets have ``P_hit >= delta`` (inf if never).

        Each target's crossing of ``E = -ln(1 - delta)`` is located by linear interpolation of
        its cumulative exposure between grid points; the answer is the k-th smallest crossing.
        O(targets * grid).
        """
        if k < 0 or int(k) != k:
            raise ValueError(f"k must be a non-negative integer, got {k}")
        required = _required_exposure(delta)
        if k == 0:
            return 0.0
        if k > len(self.exposure):
            return math.inf
        t = self.exposure_t_s
        crossings = np.full(len(self.exposure), math.inf)
        for i, e in enumerate(self.exposure):
            j = int(np.searchsorted(e, required, side="left"))  # first grid point with e >= required
            if j == len(e):
                continue
            if j == 0:
                crossings[i] = t[0]
            else:
                frac = (required - e[j - 1]) / (e[j] - e[j - 1])
                crossings[i] = t[j - 1] + frac * (t[j] - t[j - 1])
        return float(np.sort(crossings)[k - 1])

    def to_dict(self) -> dict:
        """Plain lists and floats; JSON-safe (``json.dumps(..., allow_nan=False)`` works)."""
        return {
            "coverage_fractions": _encode(self.coverage_fractions),
            "coverage_times_s": _encode(self.coverage_times_s),
            "final_coverage": float(self.final_coverage),
            "exposure_t_s": _encode(self.exposure_t_s),
            "exposure": [_encode(row) for row in self.exposure],
        }

    @classmethod
    def from_dict(cls, data: dict) -> Evaluation:
        try:
            fractions = _decode(data["coverage_fractions"])
            times = _decode(data["coverage_times_s"])
            t_grid = _decode(data["exposure_t_s"])
            rows = [_decode(row) for row in data["exposure"]]
            final = float(data["final_coverage"])
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f"not an Evaluation dict: {error}") from None
        if len(fractions) != len(times) or any(len(row) != len(t_grid) for row in rows):
            raise ValueError("Evaluation dict has inconsistent array lengths")
        exposure = np.array(rows, float).reshape(len(rows), len(t_grid))
        return cls(fractions, times, final, t_grid, exposure)


def evaluate(world: MapSpec, robots: Sequence[RobotSpec], trajectories: Sequence[Trajectory], *,
             cell_m: float = 2.0, dt_s: float = 1.0) -> Evaluation:
    """Score a fleet's trajectories on ``world``: coverage over time and per-target exposure.

    ``robots[i]`` flew ``trajectories[i]``. The exposure grid is ``0, dt_s, 2 dt_s, ...`` up to
    the first grid point at or after the longest trajectory's end.
    Cost: see :func:`first_visit_times_s` and :func:`exposure_curves` (measured per run:
    docs/performance.md, benchmarks/bench_evaluator.py).
    """
    if len(robots) == 0:
        raise ValueError("the fleet has no robots")
    if len(robots) != len(trajectories):
        raise ValueError(f"{len(robots)} robots but {len(trajectories)} trajectories")
    if not (dt_s > 0 and math.isfinite(dt_s)):
        raise ValueError(f"dt_s must be positive and finite, got {dt_s}")
    first_visit = first_visit_times_s(world, trajectories, [r.sensing_radius_m for r in robots], cell_m)
    if not world.is_rectangle:  # score only the cells whose centre lies in the area to cover
        first_visit = first_visit[free_cell_mask(world, cell_m)]
    sorted_t_s, _ = coverage_curve(first_visit)
    n_cells = first_visit.size
    steps = np.arange(COVERAGE_GRID_STEPS + 1)
    needed = -(-steps * n_cells // COVERAGE_GRID_STEPS)  # ceil(step/1000 * n_cells), exactly in integers
    coverage_times = np.full(len(steps), math.inf)
    coverage_times[needed == 0] = 0.0
    reached = (needed >= 1) & (needed <= len(sorted_t_s))
    coverage_times[reached] = sorted_t_s[needed[reached] - 1]

    horizon_s = max(traj.duration_s for traj in trajectories)
    t_grid = np.arange(max(0, math.ceil(horizon_s / dt_s - 1e-9)) + 1) * dt_s
    exposure = exposure_curves(world.targets_xy, robots, trajectories, t_grid)
    return Evaluation(steps / COVERAGE_GRID_STEPS, coverage_times, len(sorted_t_s) / n_cells, t_grid, exposure)
