"""Phase diagrams: every cell equals a brute-force scan, nested grids agree, bad --vary specs fail cleanly."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from simulation.geometry import free_area_m2
from simulation.store import ResultStore

from milpdesign.cli import main
from milpdesign.decisions.phase import INFEASIBLE, Axis, _with_requirements, phase, summary_lines
from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import InputError
from milpdesign.model.problem import DesignProblem
from milpdesign.model.study import load_study
from milpdesign.solvers.enumeration import candidate_points
from milpdesign.tables.design_table import build_design_table
from milpdesign.tables.store_access import simulate_study

STUDY = "tests/data/mini.toml"


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    cache = tmp_path_factory.mktemp("phase") / "cache"
    study = load_study(STUDY)
    simulate_study(study, load_catalog(), cache_dir=cache, workers=2, progress=False)
    return study, cache


def _brute_force(study, task, catalog, cache, params, minimize="cost_usd"):
    """The least ``minimize`` over every admissible row's closed-form design within the cell's budgets."""
    with ResultStore.open(cache) as s:
        table = build_design_table(study, _with_requirements(task, params), catalog, s)
    budgets = {k: v for k, v in params.items() if k.startswith("max_")}
    _, points = candidate_points(DesignProblem(table, catalog, study.constraints.with_budgets(**budgets)))
    return min((getattr(p, minimize) for p in points), default=None)


def test_every_cell_equals_a_brute_force_scan(store):
    study, cache = store
    catalog = load_catalog()
    axes = [Axis.parse("coverage=0.8:0.98:4"), Axis.parse("max_time_s=10:130:4")]
    diagram = phase(study, catalog, axes=axes, cache_dir=cache, progress=False)
    assert len(diagram.cells) == 16 and diagram.runs > 0 and diagram.simulated_now == 0 and diagram.runs_cpu_s > 0
    feasible = 0
    for cell in diagram.cells:
        best = _brute_force(study, study.tasks[0], catalog, cache, cell.params)
        if best is None:
            assert cell.design is None and cell.label == INFEASIBLE and cell.reason
        else:
            feasible += 1
            assert cell.design is not None
            assert math.isclose(cell.design.cost_usd, best, rel_tol=1e-9)
            assert cell.design.time_s <= cell.params["max_time_s"] * (1 + 1e-9)
    assert 0 < feasible < len(diagram.cells)  # the grid crosses the feasibility boundary


def test_detection_cells_equal_a_brute_force_scan(store):
    study, cache = store
    catalog = load_catalog()
    task = study.tasks[1]  # detect 2 of 3 on T
    axes = [Axis.parse("targets_required=1:3:3"), Axis.parse("delta=0.5:0.95:3")]
    diagram = phase(study, catalog, axes=axes, task=task, minimize="energy_wh", cache_dir=cache, progress=False)
    for cell in diagram.cells:
        best = _brute_force(study, task, catalog, cache, cell.params, minimize="energy_wh")
        assert (cell.design is None) == (best is None)
        if best is not None:
            assert math.isclose(cell.design.energy_wh, best, rel_tol=1e-9)


def test_nested_grids_agree_and_no_class_vanishes(store):
    """Doubling the resolution keeps every coarse grid point's class, so no region vanishes."""
    study, cache = store
    catalog = load_catalog()
    coarse = phase(study, catalog, axes=[Axis.parse("max_time_s=10:130:4")], cache_dir=cache, progress=False)
    fine = phase(study, catalog, axes=[Axis.parse("max_time_s=10:130:7")], cache_dir=cache, progress=False)
    fine_by_value = {c.params["max_time_s"]: c.label for c in fine.cells}
    for cell in coarse.cells:
        assert fine_by_value[cell.params["max_time_s"]] == cell.label
    assert set(coarse.classes()) <= set(fine.classes())
    # Monotone in the time budget: the least cost never rises as the budget grows.
    costs = [c.design.cost_usd if c.design else math.inf for c in fine.cells]
    assert all(a >= b - 1e-9 for a, b in itertools.pairwise(costs))


def test_area_axis_scales_maps_and_reuses_the_unscaled_runs(store):
    study, cache = store
    catalog = load_catalog()
    own_km2 = free_area_m2(study.maps["S"]) / 1e6  # 0.024
    diagram = phase(study, catalog, axes=[Axis.parse(f"area_km2=0.012:{own_km2:g}:2")], cache_dir=cache,
                    workers=2, progress=False)
    n_fleet_runs = diagram.runs // 2
    assert diagram.simulated_now == n_fleet_runs  # only the scaled map was simulated
    small, own = (c.design for c in diagram.cells)
    assert small is not None and own is not None and small.cost_usd <= own.cost_usd + 1e-9


def test_summary_counts_match_the_grid(store):
    study, cache = store
    diagram = phase(study, load_catalog(), axes=[Axis.parse("coverage=0.8:0.98:3"), Axis.parse("max_time_s=10:130:3")],
                    cache_dir=cache, progress=False)
    lines = summary_lines(diagram)
    counts = [int(line.split()[2]) for line in lines if " of the 9 cells" in line]
    assert sum(counts) == 9 and len(counts) == len(diagram.classes())
    frame = diagram.to_frame()
    assert len(frame) == 9 and set(frame["class"]) == set(diagram.classes())


@pytest.mark.parametrize("spec, needle", [
    ("speed=1:2:3", "unknown parameter 'speed'"),
    ("coverage=0.9:0.8:3", "START < STOP"),
    ("coverage=0.8:0.9:1", "N must be in 2..100"),
    ("coverage=0.8:1.5:3", "values must lie in"),
    ("coverage=0.8:0.9", "START:STOP:N"),
    ("coverage", "PARAM=START:STOP:N"),
    ("coverage=a:0.9:3", "must be numbers"),
    ("targets_required=1:4:3", "integer grid values"),
    ("area_km2=0:1:3", "values must lie in"),
])
def test_bad_vary_specs_are_one_line_errors(spec, needle):
    with pytest.raises(InputError, match=needle) as info:
        Axis.parse(spec)
    assert "\n" not in str(info.value) and "--vary" in str(info.value)


def test_cli_rejects_bad_grids_without_traceback(store, capsys, tmp_path):
    _, cache = store
    base = ["phase", STUDY, "--cache", str(cache), "--out", str(tmp_path)]
    assert main([*base, "--vary", "delta=0.5:0.9:3"]) == 2  # task 1 has no detection requirement
    assert "no detection requirement" in capsys.readouterr().err
    assert main(base + ["--vary", "coverage=0.8:0.9:2"] * 2) == 2
    assert "varied twice" in capsys.readouterr().err
    assert main([*base, "--task", "2", "--vary", "targets_required=1:4:4"]) == 2
    err = capsys.readouterr().err
    assert "only 3 targets" in err and "Traceback" not in err


def test_cli_writes_csv_figure_and_summary(store, capsys, tmp_path):
    _, cache = store
    assert main(["phase", STUDY, "--cache", str(cache), "--out", str(tmp_path), "--vary", "coverage=0.8:0.98:3",
                 "--vary", "max_time_s=10:130:3", "--classify", "planner"]) == 0
    out = capsys.readouterr().out
    assert "of the 9 cells" in out
    assert (tmp_path / "phase.png").stat().st_size > 10_000
    text = (tmp_path / "README.md").read_text()
    assert "nan" not in text and "![phase diagram](phase.png)" in text
    rows = (tmp_path / "phase.csv").read_text().splitlines()
    assert len(rows) == 10 and rows[0].startswith("coverage,max_time_s,class,planner,fleet")
    assert np.all([r.split(",")[2] in ("AGD", "DARP", "MRTA", INFEASIBLE) for r in rows[1:]])


def test_scaled_polygon_map_keeps_its_shape_and_reaches_the_area():
    from milpdesign.decisions.phase import _scaled_map
    world = load_study("harbour").maps["harbour"]
    scaled = _scaled_map(world, 2 * free_area_m2(world) / 1e6)
    assert math.isclose(free_area_m2(scaled), 2 * free_area_m2(world), rel_tol=1e-9)
    assert len(scaled.holes_xy) == len(world.holes_xy) and len(scaled.no_go) == len(world.no_go)
    assert scaled.starts_xy[0] == pytest.approx(tuple(math.sqrt(2) * c for c in world.starts_xy[0]))
    assert _scaled_map(world, free_area_m2(world) / 1e6) is world  # its own area: same map, same runs
