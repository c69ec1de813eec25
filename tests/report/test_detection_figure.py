"""The detection figure's per-target detection times agree with the simulated run's evaluation."""
from __future__ import annotations

import math

import numpy as np

from simulation.run import RunSpec, simulate

from milpdesign.decisions.examples import detection_map, simulate_detections
from milpdesign.model.catalog import load_catalog
from milpdesign.model.fleet import Fleet
from milpdesign.model.study import load_study
from milpdesign.report.detection_figure import plot_simulated_detections

STUDY = "tests/data/mini.toml"
FLEET = Fleet.parse("1 aerial_m V1 + 1 ground V2")


def test_detection_times_match_the_run_evaluation(tmp_path):
    study, catalog = load_study(STUDY), load_catalog()
    map_name, delta = detection_map(study)
    assert (map_name, delta) == ("T", 0.9)
    simulated = simulate_detections(study, catalog, "AGD", FLEET, map_name, delta)
    world, robots, trajectories = simulated.world, simulated.robots, simulated.trajectories
    t_grid, p_hit, detections = simulated.t_grid, simulated.p_hit, simulated.detections
    sim = study.simulation
    spec = RunSpec.build(world, "AGD", [catalog.robot_spec(t, v) for t, v in FLEET.robots()],
                         cell_m=sim.cell_m, dt_s=sim.dt_s, ds_m=sim.ds_m, seed=sim.seed)
    ev = simulate(spec).evaluation
    times = sorted(d.time_s for d in detections)
    assert times == [ev.time_to_detect_s(k, delta) for k in range(1, len(times) + 1)]
    for d, p in zip(detections, p_hit):
        if math.isfinite(d.time_s):  # the exposure crosses -ln(1 - delta) at the detection time, not before
            exposure = -np.log1p(-np.minimum(p, 1 - 1e-15))
            assert np.interp(d.time_s, t_grid, exposure) >= -math.log1p(-delta) - 1e-9
            assert np.all(p[t_grid < d.time_s - 1] < delta)
            tr = trajectories[d.robot]
            nearest = min(math.dist((np.interp(d.time_s, t.t_s, t.x_m), np.interp(d.time_s, t.t_s, t.y_m)),
                                    d.target_xy) for t in trajectories)
            assert math.dist((np.interp(d.time_s, tr.t_s, tr.x_m), np.interp(d.time_s, tr.t_s, tr.y_m)),
                             d.target_xy) == nearest <= max(r.sensing_radius_m for r in robots)
    assert sum(map(math.isfinite, times)) >= 1
    png = plot_simulated_detections(simulated, "AGD", FLEET, delta, tmp_path / "det.png")
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 20_000
