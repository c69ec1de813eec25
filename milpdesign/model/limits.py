"""Every limit on user input, in one place: value ranges, name rules, file sizes and the size
budget of a study (runs, robots, raster cells, geometry).

Two kinds of limit, told apart by :attr:`Limit.forceable`:

- validity rules (a value outside them is meaningless or breaks a computation: a coverage of 0,
  a map of 1e308 m, a name with a newline) are never lifted;
- size limits (the work a valid input asks for: runs, robots per fleet, raster cells, polygon
  vertices, holes, zones, targets) are checked before any work starts and the CLI's ``--force``
  lifts them (:func:`milpdesign.model.budget.check_budget`).

The schema (:mod:`milpdesign.model.schema`) refers to these objects, and ``docs/limits.md`` is
generated from both (:func:`milpdesign.model.schema.limits_markdown`), so the documentation cannot
drift from the checks.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from milpdesign.model.validation import Range

# --- value ranges (validity rules) ---------------------------------------------------------------

MAP_SIDE = Range(1, 100_000, "m")  # a rectangle's side, and each side of a polygon map's bounding box
COORDINATE = Range(0, 100_000, "m")  # every polygon vertex, depot and target coordinate
MAX_TARGETS = 1000
TARGET_COUNT = Range(0, MAX_TARGETS, integer=True)
SEED = Range(0, 2**63 - 1, integer=True)
ROBOT_COUNT = Range(0, 1000, integer=True)
FLEET_TOTAL = Range(1, ROBOT_COUNT.high, integer=True)
FRACTION = Range(0, 1, low_open=True)  # subnormal values are refused by every Range
DETECT_K = Range(1, MAX_TARGETS, integer=True)
# A finer path step or time grid multiplies samples per run (a Case Study I robot: ~13 km of path).
# A cell below 1 cm resolves nothing a path sampled every ds_m >= 0.1 m can; it also bounds the
# raster's cell count to ~1e14 on the largest map, where it stays a number (1e-300 m overflows).
CELL = Range(0.01, 100, "m")  # and the raster-cell limit below
DT = Range(0.1, 3600, "s")
ALTITUDE = Range(0, 10_000, "m")  # [launch]: the aerial robots' working altitude
CLIMB_RATE = Range(0, 100, "m/s", low_open=True)  # [launch]: their climb and descent speed
DS = Range(0.1, 100, "m")

# A mission's flight altitude above home (milpdesign.decisions.mission): above any multirotor's
# ceiling, and MAVLink carries it as a 32-bit float (1e308 m would be written as inf).
MISSION_ALTITUDE = Range(0, 10_000, "m", low_open=True)

# Catalog columns (milpdesign.model.catalog): physically plausible ranges; the paper's values sit well
# inside, the bounds catch typos, overflow such as 1e308 and near-zero values that would make a run
# take forever. cost_usd and mass_kg alike in both files.
CATALOG_RANGES = {
    "rho_wh_per_kg": Range(1, 1000, "Wh/kg"), "alpha_wh_per_usd": Range(0.01, 100, "Wh/USD"),
    "v_max_mps": Range(0.1, 100, "m/s"), "a_lat_max_mps2": Range(0.01, 100, "m/s^2"),
    "a_lon_max_mps2": Range(0.01, 100, "m/s^2"), "r_turn_m": Range(0.01, 1000, "m"),
    "turn_rate_max_radps": Range(0.01, 100, "rad/s"), "c_vel_ws2_per_m2": Range(0, 1000, "W s^2/m^2"),
    "c_acc_ws2_per_m": Range(0, 1000, "W s^2/m"), "m_max_kg": Range(0, 10_000, "kg", low_open=True),
    "p_idle_w": Range(0, 100_000, "W"), "cost_usd": Range(0, 10_000_000, "USD"), "mass_kg": Range(0, 10_000, "kg"),
    "sensing_radius_m": Range(1, 10_000, "m"), "lambda_base_per_s": Range(0, 100, "1/s"),
    "sigma_d_m": Range(0.01, 10_000, "m"), "beta_v_s_per_m": Range(0, 100, "s/m"), "p_req_w": Range(0, 100_000, "W"),
}

# --- names ---------------------------------------------------------------------------------------

# A study name is its report folder's name; a robot type, actuation variant, battery technology or
# sensing module is one word of a fleet label ("1 aerial_m V1 + 2 ground V2", Fleet.parse) and of
# file names; map names are words of figure file names (detections_<map>.png) and of run keys.
STUDY_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
TYPE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,39}")
MODULE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,39}")
MAP_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9 _.()-]{0,63}")
MAX_TEXT_CHARS = 200  # titles, task and comparison names: any printable text (escaped where written)

# --- files ---------------------------------------------------------------------------------------

MAX_STUDY_BYTES = 4 * 2**20  # a study file (TOML); the bundled ones are < 2 KB
MAX_GEOJSON_BYTES = 32 * 2**20  # a GeoJSON area (harbour.geojson: 1.3 KB)
MAX_CATALOG_BYTES = 4 * 2**20  # each catalog CSV (the paper's: < 1 KB)
MAX_MEMO_BYTES = 4 * 2**20  # the solve memo, solved.json (decisions.solve_memo; ~60 studies' fronts)
MAX_MEMO_DEPTH = 8  # nesting of one memo entry's JSON (a front: entry, front, points, point, types, type)

# --- size budget (lifted by --force) -------------------------------------------------------------
# What each limit costs at its value: docs/performance.md, "Size limits" (benchmarks/bench_size_limits.py).
MAX_RUNS = 20_000  # simulation time is linear in the runs (Case Study I has 1026)
MAX_ROBOTS_PER_FLEET = 100  # a run's cost grows about linearly in its robots
# peak memory of one run per coverage-raster cell (bench_size_limits.py: 1.3 M - 20 M cells)
RASTER_BYTES_PER_CELL = 140
MAX_RASTER_CELLS = 10_000_000  # ~1.3 GiB per run and worker (Case Study I: 80 000 cells)
# Planner and executor work grows with the vertices of every blocked area (avoidance detours test
# each link against each edge): the harbour map has 18 vertices in all.
MAX_VERTICES_PER_POLYGON = 2_000
MAX_VERTICES_PER_MAP = 10_000
MAX_HOLES = 100
MAX_ZONES = 100
MAX_DEPOTS = 100


@dataclass(frozen=True)
class Limit:
    """One documented limit: what it bounds, its value, and whether ``--force`` lifts it."""

    what: str
    value: str
    forceable: bool
    why: str


SIZE_LIMITS = (
    Limit("runs of a study (planner x fleet x task map)", f"{MAX_RUNS:,}", True,
          "about 6 min of simulation on 2 cores at Case Study I's cost per run"),
    Limit("robots in one fleet", f"{MAX_ROBOTS_PER_FLEET:,}", True, "a run's cost grows with its robots"),
    Limit("coverage-raster cells per map", f"{MAX_RASTER_CELLS:,}", True,
          f"~{RASTER_BYTES_PER_CELL} bytes per cell and run (1.3 GiB at the limit)"),
    Limit("vertices of one polygon (boundary, hole or zone)", f"{MAX_VERTICES_PER_POLYGON:,}", True,
          "planning and collision-free detours test every link against every edge"),
    Limit("vertices of one map in all", f"{MAX_VERTICES_PER_MAP:,}", True, "the same, summed over the map"),
    Limit("holes per map", f"{MAX_HOLES:,}", True, "each hole is a blocked area for ground robots"),
    Limit("no-go zones per map", f"{MAX_ZONES:,}", True, "each zone is a blocked area"),
    Limit("depots per map", f"{MAX_DEPOTS:,}", True, "starts are assigned round robin"),
    Limit("targets per map", f"{MAX_TARGETS:,}", False, "detection is evaluated per target and time step"),
    Limit("study file size", f"{MAX_STUDY_BYTES // 2**20} MiB", False, "read whole before parsing"),
    Limit("GeoJSON file size", f"{MAX_GEOJSON_BYTES // 2**20} MiB", False, "read whole before parsing"),
    Limit("catalog CSV file size", f"{MAX_CATALOG_BYTES // 2**20} MiB", False, "read whole before parsing"),
    Limit("title, task and comparison names", f"{MAX_TEXT_CHARS} characters", False,
          "one printable line; escaped in Markdown"),
    Limit("files of the results-store folder (results.sqlite, its -wal, -shm and -journal files, solved.json)",
          "regular files inside the folder", False,
          "a FIFO would block, a device would read without end, a link out would read or write elsewhere: "
          "one line naming the file"),
    Limit("solve memo (solved.json) size, read and written", f"{MAX_MEMO_BYTES // 2**20} MiB", False,
          "read whole; a larger file is ignored with a warning and rewritten"),
    Limit("solve memo entries", f"SHA-256 sealed, nested at most {MAX_MEMO_DEPTH} deep, finite numbers", False,
          "each remembered point is re-checked against the design table; a changed or damaged entry is solved "
          "again, with one warning"),
    Limit("--solver pyomo:NAME", "a solver name Pyomo's SolverFactory registers", False,
          "an unregistered name or a path would be run as a program"),
)

# Options of commands that run one design (milpdesign.decisions.trajectory and .mission).
OPTION_LIMITS = (
    Limit("mission --altitude-m", str(MISSION_ALTITUDE), False,
          "above any multirotor's ceiling; MAVLink carries it as a 32-bit float"),
    Limit("trajectory and mission --fleet", "a fleet of the study's design space ([fleet] or a comparison)", True,
          "a run outside the limits is none of the study's designs, and its size is what they bound"),
)

# Rules between values, files and options (one line each, exit 2, unless marked a warning).
RULES = (
    "GeoJSON: a position is [x, y] or [x, y, z]; every ring is closed (its last position repeats its first, "
    "at least 4 positions: RFC 7946; KML rings alike, KML 2.2).",
    "A ring (boundary, hole, no-go zone) whose points lie on one line is refused, in a GeoJSON or KML file "
    "before projection (where it would become a sliver) as in a study file.",
    "`crs` only with `geojson` or `kml`: a rectangle's or a boundary's metres have no CRS.",
    "Text files (study, catalog, GeoJSON, KML) are UTF-8; another encoding is named when it can be told "
    "(UTF-16 by its byte-order mark, else Latin-1 / Windows-1252).",
    "Catalog numbers are plain ASCII decimals (`1000`, `1e3`, `.5`); `1_000`, `1,000` and non-ASCII digits "
    "are refused.",
    "With `[uncertainty] scenarios = 0` (or absent), `seed`, `start_jitter_m`, `speed_factor`, `power_factor`, "
    "`dropout_per_hour` and `resample_targets` have no effect and are refused, as is a risk level: a task's "
    "`risk`, `--risk` and `phase --vary risk`.",
    "`mission --max-waypoints`: a warning, with the deviation reached, for each robot whose budget needs a "
    "tolerance above `--tolerance-m`.",
)
