"""The report's detection times read from the design's stored run equal those of the run flown again,
and a report whose detection figure is current does not fly it again."""
from __future__ import annotations

import math

import pytest

from simulation.store import ResultStore
from simulation.tabulation import tabulate
from tests.support.reports import synthetic_result, write_report

import milpdesign.decisions.examples as examples
from milpdesign.decisions.examples import detection_map, simulate_detections, stored_detections
from milpdesign.model.catalog import load_catalog
from milpdesign.model.errors import MissingResultsError
from milpdesign.model.fleet import Fleet
from milpdesign.model.study import load_study
from milpdesign.tables.study_runs import study_run_spec

STUDY = "tests/data/mini.toml"
FLEETS = [Fleet.parse("1 aerial_m V1 + 1 ground V2"), Fleet.parse("1 ground V1")]


@pytest.mark.parametrize("planner", ["AGD", "MRTA"])
def test_stored_detection_times_equal_the_simulated_ones(tmp_path, planner):
    study, catalog = load_study(STUDY), load_catalog()
    map_name, delta = detection_map(study)
    assert (map_name, delta) == ("T", 0.9)
    with ResultStore.open(tmp_path) as store:
        with pytest.raises(MissingResultsError, match="not stored"):
            stored_detections(study, catalog, planner, FLEETS[0], map_name, delta, store)
        tabulate([study_run_spec(study, catalog, planner, f, map_name) for f in FLEETS], store, workers=1,
                 progress=False)
        for fleet in FLEETS:
            stored = stored_detections(study, catalog, planner, fleet, map_name, delta, store)
            simulated = simulate_detections(study, catalog, planner, fleet, map_name, delta)
            assert stored.times_s == tuple(d.time_s for d in simulated.detections)  # bit for bit
            assert len(stored.times_s) == len(study.maps[map_name].targets_xy)
            assert stored.spec.key == study_run_spec(study, catalog, planner, fleet, map_name).key
    assert any(math.isfinite(t) for t in stored.times_s)


def test_a_report_with_a_current_detection_figure_does_not_fly_it_again(tmp_path, monkeypatch):
    catalog = load_catalog()
    study = load_study(STUDY)
    synthetic = synthetic_result(study, catalog)
    out = tmp_path / study.name
    first = write_report(synthetic, catalog, out).read_text()
    png = out / "detections_t.png"
    before = png.read_bytes()
    assert "## Detections on map T" in first and "Detection times, target by target: T1 " in first
    monkeypatch.setattr(examples, "simulate_detections", lambda *a: pytest.fail("flew a current figure's run again"))
    assert write_report(synthetic, catalog, out).read_text() == first
    assert png.read_bytes() == before
    png.write_bytes(b"\x89PNG stale")  # a figure not drawn from this run is drawn again
    monkeypatch.undo()
    assert write_report(synthetic, catalog, out).read_text() == first
    assert png.read_bytes() == before
