"""The planner comparison figure (``planners.png``) draws each plan as flown: from the robot's
launch point, through its waypoints, around the areas its kind may not enter. On the harbour map
of harbour-hetero the straight links of a ground robot's plan cross the fenced zone; the lines
drawn, read back from the figure's artists, do not."""
from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon

from milpdesign.decisions.examples import example_runs, plan_examples
from milpdesign.model.catalog import load_catalog
from milpdesign.model.fleet import Fleet
from milpdesign.model.study import load_study
from milpdesign.report import map_figure
from milpdesign.report.examples import plot_planner_comparison

STUDY = "data/studies/harbour-hetero.toml"
FLEET = "1 aerial_m V1 + 1 aerial_l V2 + 1 ground V1"  # the report's example fleet there


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    """(example, plans, figure): every planner's plan of the fleet and the figure drawn from them."""
    study, catalog = load_study(STUDY), load_catalog()
    example = example_runs(study, catalog, study.planners[0], Fleet.parse(FLEET))
    plans = plan_examples(example)
    figures = []
    real = map_figure._save

    def keep(fig, path, digest=None):
        figures.append(fig)
        return real(fig, path, digest)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(map_figure, "_save", keep)
        plot_planner_comparison(example, plans, tmp_path_factory.mktemp("plans") / "planners.png")
    return example, plans, figures[0]


def _ground_zones(world) -> list[Polygon]:
    zones = [Polygon(z.polygon_xy) for z in world.no_go if "ground" in z.blocks]
    assert zones, "the map has a zone that blocks ground robots"
    return zones


def _crosses(xy: np.ndarray, zones: list[Polygon]) -> bool:
    line = LineString(xy)
    return any(not line.intersection(zone.buffer(-1e-6)).is_empty for zone in zones)


def test_no_drawn_line_of_a_ground_robot_crosses_a_ground_zone(drawn):
    example, plans, fig = drawn
    spec = next(iter(example.specs.values()))
    zones = _ground_zones(spec.world)
    labels = {map_figure.robot_label(i, r) for i, r in enumerate(spec.robots) if r.kind == "ground"}
    axes = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title().split("\n")[0] for ax in axes] == list(plans.plans)
    for ax in axes:
        lines = [line for line in ax.get_lines() if line.get_label() in labels]
        assert len(lines) == len(labels)
        for line in lines:
            assert not _crosses(np.asarray(line.get_xydata()), zones), ax.get_title()
    # the straight-line plans do cross it: the figure would read as a violation without the detours
    straight = [np.vstack([start, np.asarray(wps).reshape(-1, 2)])
                for plan in plans.plans.values()
                for robot, start, wps in zip(spec.robots, plan.launch_points(spec.starts_xy), plan.waypoints)
                if robot.kind == "ground" and len(wps)]
    assert any(_crosses(xy, zones) for xy in straight)


def test_routes_start_at_the_launch_point_and_visit_every_waypoint_in_order(drawn):
    example, plans, _ = drawn
    for planner, plan in plans.plans.items():
        spec = example.specs[planner]
        for start, wps, route in zip(plan.launch_points(spec.starts_xy), plan.waypoints, plans.routes[planner]):
            assert np.allclose(route[0], start)
            k = 1
            for wp in np.asarray(wps).reshape(-1, 2):  # each waypoint is a later vertex of the route
                while k < len(route) and not np.allclose(route[k], wp):
                    k += 1
                assert k < len(route), (planner, wp)
                k += 1
