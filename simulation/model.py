"""Plain value types shared by every simulation stage.

The simulation never imports :mod:`milpdesign`; the design side converts its catalog rows
into these values. Units are in the field names.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class RobotSpec:
    """What planners, the executor and the evaluator need to know about one robot.

    Built from one actuation row and the sensing row of its type. ``p_idle_w`` is the
    platform idle power and ``p_req_w`` the sensing module's draw; both are paid every second
    the robot operates.
    """

    robot_type: str  # a catalog robot type, e.g. aerial_m | aerial_l | ground
    variant: str  # actuation variant, V1 | V2
    v_max_mps: float
    a_lat_max_mps2: float
    a_lon_max_mps2: float
    r_turn_m: float
    turn_rate_max_radps: float
    c_vel_ws2_per_m2: float
    c_acc_ws2_per_m: float
    p_idle_w: float
    p_req_w: float
    sensing_radius_m: float
    lambda_base_per_s: float
    sigma_d_m: float
    beta_v_s_per_m: float
    path_type: str = "reeds_shepp"
    # aerial | ground: which no-go zones and holes the robot may cross (aerial robots fly over
    # holes; ground robots may not enter them). Empty: the catalog's default, robot_kind(robot_type).
    kind: str = ""

    def __post_init__(self):
        if not self.kind:
            object.__setattr__(self, "kind", robot_kind(self.robot_type))
        if self.kind not in ROBOT_KINDS:
            raise ValueError(f"unknown robot kind {self.kind!r}; expected one of {', '.join(ROBOT_KINDS)}")

    @property
    def label(self) -> str:
        return f"{self.robot_type}:{self.variant}"


ROBOT_KINDS = ("aerial", "ground")


def robot_kind(robot_type: str) -> str:
    """The default kind of a robot type that declares none (catalogs written before robot types
    declared their kind): aerial for a name starting with 'aerial', ground otherwise."""
    return "aerial" if robot_type.startswith("aerial") else "ground"


@dataclass(frozen=True)
class NoGoZone:
    """A polygon that robots of the kinds in ``blocks`` may not enter. It is still area to cover:
    robots of other kinds may cover it, and sensing reaches into it from outside."""

    polygon_xy: tuple[tuple[float, float], ...]
    blocks: tuple[str, ...]


@dataclass(frozen=True)
class MapOrigin:
    """Where a map lies on Earth: map point (x, y) is (x + x_m, y + y_m) in the projected, metric
    coordinate reference system ``crs`` (an authority code such as ``"EPSG:32632"``, or WKT).

    The simulation never reads it (planners, executor and evaluator work in map metres); it lets
    the design side write every output back in longitude/latitude (milpdesign.model.georef)."""

    crs: str
    x_m: float
    y_m: float


@dataclass(frozen=True)
class MapSpec:
    """A workspace inside the box [0, width_m] x [0, height_m].

    The plain form is the whole rectangle. A polygon map adds ``boundary_xy`` (a simple polygon,
    its bounding box inside the rectangle, which :mod:`milpdesign.model.maps` sizes to fit), ``holes_xy``
    (areas that need no coverage; ground robots may not enter them), ``no_go`` zones and depots
    ``starts_xy`` (robots start there). Geometry lives in :mod:`simulation.geometry`; a map
    without any of these is the rectangle and behaves exactly as before they existed.

    ``targets_xy`` are hidden target locations: only the evaluator reads them, never a planner.

    ``origin`` (a :class:`MapOrigin`, or None for a map in plain metres) georeferences the map. It
    is not part of the map's value: equality, hashing and run keys (simulation.run) ignore it, so
    the same area read from longitude/latitude or from projected metres is the same map and shares
    its stored runs.
    """

    name: str
    width_m: float
    height_m: float
    targets_xy: tuple[tuple[float, float], ...] = ()
    boundary_xy: tuple[tuple[float, float], ...] = ()
    holes_xy: tuple[tuple[tuple[float, float], ...], ...] = ()
    no_go: tuple[NoGoZone, ...] = ()
    starts_xy: tuple[tuple[float, float], ...] = ()
    origin: MapOrigin | None = field(default=None, compare=False)

    @property
    def is_rectangle(self) -> bool:
        """True for the plain rectangle: no boundary polygon, holes or no-go zones."""
        return not (self.boundary_xy or self.holes_xy or self.no_go)

    def scaled(self, factor: float, name: str) -> MapSpec:
        """This map with every coordinate multiplied by ``factor`` (area by factor^2), renamed; a
        scaled map is no longer where the original lies, so it has no origin."""
        def pts(points):
            return tuple((x * factor, y * factor) for x, y in points)
        return MapSpec(name, self.width_m * factor, self.height_m * factor, pts(self.targets_xy),
                       pts(self.boundary_xy), tuple(pts(h) for h in self.holes_xy),
                       tuple(NoGoZone(pts(z.polygon_xy), z.blocks) for z in self.no_go), pts(self.starts_xy))


@dataclass
class Plan:
    """A planner's output: one waypoint array (k, 2) per robot, in fleet order.

    ``regions`` holds the shapely geometry each robot was assigned (for plots and tests);
    ``notes`` records fallbacks or non-convergence, empty when the planner ran as designed;
    ``starts_xy``, when set, the launch point of every robot chosen by the planner (free
    disposal deploys the active robots where a smaller fleet would start), otherwise the run's;
    ``feasible`` is False when the planner found that the fleet physically cannot meet the run's
    coverage target (the reason leads the notes).
    """

    planner: str
    waypoints: list[np.ndarray]
    regions: list = field(default_factory=list)
    notes: str = ""
    starts_xy: tuple | None = None
    feasible: bool = True

    def launch_points(self, starts_xy) -> list:
        """Where each robot starts: the planner's launch points, else ``starts_xy`` (the run's)."""
        return list(starts_xy if self.starts_xy is None else self.starts_xy)


@dataclass
class Trajectory:
    """A dynamically feasible, time-parameterised motion of one robot.

    All arrays share one length. ``energy_wh`` is the cumulative energy drawn since t = 0
    (non-decreasing). ``v_mps`` is the signed speed along the path (negative when reversing).
    """

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray
    v_mps: np.ndarray
    a_mps2: np.ndarray
    energy_wh: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1]) if len(self.t_s) else 0.0
