"""Launch and return legs (simulation.run.Legs, a task's launch_and_return, issue 37): the climb,
the return to the start and the descent, from the executor's power model."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from simulation.executor import execute
from simulation.model import MapSpec
from simulation.run import Legs, RunSpec, fly_legs, simulate

import milpdesign as md
from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import InputError
from milpdesign.model.study import load_study
from milpdesign.tables.study_runs import StudyRuns

robot = load_catalog().robot_spec
MINI_LEGS = Path(__file__).resolve().parents[1] / "data" / "mini-legs.toml"


def _straight(r, length_m: float) -> tuple[float, float]:
    """(time_s, energy_wh) of a straight leg from rest to rest under v_max and a_lon: accelerate,
    cruise, brake (length >= v^2 / a), the power model P_idle + P_req + c_vel v^2 + c_acc |a|."""
    v, a = r.v_max_mps, r.a_lon_max_mps2
    ramp_s, cruise_s = v / a, (length_m - v * v / a) / v
    p0 = r.p_idle_w + r.p_req_w
    joules = p0 * (2 * ramp_s + cruise_s) + r.c_vel_ws2_per_m2 * (2 * v ** 3 / (3 * a) + v * v * cruise_s) \
        + r.c_acc_ws2_per_m * 2 * v
    return 2 * ramp_s + cruise_s, joules / 3600.0


@pytest.mark.parametrize("kind", ["aerial_m", "ground"])
def test_one_robot_on_a_strip_adds_the_analytic_climb_return_and_descent(kind):
    """One robot sweeps a 200 m strip from its start and flies straight back: the legs add two
    vertical legs (aerial only: 30 m at 2 m/s) and the 200 m return, each as the formula says."""
    r = robot(kind, "V1")
    legs = Legs(30.0, 2.0)
    plan = execute(r, (0.0, 0.0), np.array([[200.0, 0.0]]))
    flown = fly_legs(r, (0.0, 0.0), plan, legs, ds_m=1.0)
    leg_s, leg_wh = _straight(r, 200.0)
    assert plan.duration_s == pytest.approx(leg_s, rel=1e-9)
    assert plan.energy_wh[-1] == pytest.approx(leg_wh, rel=1e-6)
    climb_w = r.p_idle_w + r.p_req_w + r.c_vel_ws2_per_m2 * 2.0 ** 2
    up_s, up_wh = (0.0, 0.0) if kind == "ground" else (15.0, (climb_w * 15.0 + 2 * r.c_acc_ws2_per_m * 2.0) / 3600)
    assert legs.vertical(r) == pytest.approx((up_s, up_wh), rel=1e-12)
    assert flown.duration_s - plan.duration_s == pytest.approx(2 * up_s + leg_s, rel=1e-9)
    assert flown.energy_wh[-1] - plan.energy_wh[-1] == pytest.approx(2 * up_wh + leg_wh, rel=1e-6)
    assert (flown.x_m[-1], flown.y_m[-1]) == pytest.approx((0.0, 0.0), abs=1e-6)  # back at its start
    assert np.all(np.diff(flown.t_s) >= 0) and np.all(np.diff(flown.energy_wh) >= 0)


def test_an_idle_robot_never_launches():
    r = robot("aerial_m", "V1")
    idle = execute(r, (5.0, 0.0), np.zeros((0, 2)))
    assert fly_legs(r, (5.0, 0.0), idle, Legs(30.0, 2.0), ds_m=1.0) is idle


def test_legs_enter_the_key_only_when_set_and_share_the_plan():
    world = MapSpec("S", 120.0, 160.0)
    plain = RunSpec.build(world, "DARP", [robot("aerial_m", "V1")], cell_m=4.0)
    flown = RunSpec.build(world, "DARP", [robot("aerial_m", "V1")], cell_m=4.0, legs=Legs(30.0, 2.0))
    assert "legs" not in plain.canonical() and flown.canonical()["legs"] == {"altitude_m": 30.0, "climb_mps": 2.0}
    assert flown.key != plain.key and flown.plan_key == plain.plan_key
    a, b = simulate(plain), simulate(flown)
    assert b.robots[0].duration_s > a.robots[0].duration_s and b.robots[0].final_energy_wh > a.robots[0].final_energy_wh
    assert b.evaluation.final_coverage >= a.evaluation.final_coverage


def test_every_time_and_energy_with_legs_is_at_least_the_coverage_only_one(tmp_path):
    study = load_study(MINI_LEGS)
    md.simulate(study, cache=tmp_path, workers=1, progress=False)
    from milpdesign.tables.store_access import study_tables
    tables = study_tables(study, load_catalog(), cache_dir=tmp_path)
    plain, legs = tables["coverage 95%"], tables["coverage 95%, launch and return"]
    assert len(plain) == len(legs) and legs["feasible"].all()
    assert (legs["time_s"] > plain["time_s"]).all()
    for column in ("energy_wh_aerial_m", "energy_wh_ground"):
        assert (legs[column] >= plain[column]).all()
        assert (legs[column] > plain[column])[plain[column] > 0].all()
    runs = StudyRuns.build(study, load_catalog())
    assert len(runs.legs) == len(runs.nominal) and len(runs.specs()) == 2 * len(runs.nominal)


def test_legs_cannot_be_combined_with_risk_or_tolerated_failures(tmp_path):
    # a risk level needs sampled missions: the legs' study samples some here, so the combination is what fails
    sampled = MINI_LEGS.read_text() + "\n[uncertainty]\nscenarios = 4\n"
    for extra in ("risk = 0.9", "tolerate_failures = 1"):
        path = tmp_path / "bad.toml"
        path.write_text(sampled.replace("launch_and_return = true", f"launch_and_return = true\n{extra}"))
        with pytest.raises(InputError, match=r"launch_and_return.*cannot be combined"):
            load_study(path)
    path = tmp_path / "bad.toml"
    path.write_text(MINI_LEGS.read_text().replace("climb_rate_mps = 2", "climb_rate_mps = 0"))
    with pytest.raises(InputError, match="climb_rate_mps"):
        load_study(path)
    assert math.isclose(load_study(MINI_LEGS).launch.altitude_m, 30.0)
