"""The mission-time spread figure is drawn again only when the times it shows change."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from milpdesign.report.robust import plot_time_spread


def _analysis(shift_s: float = 0.0) -> SimpleNamespace:  # what the figure reads of a RobustAnalysis
    return SimpleNamespace(n_scenarios=4, spread={"AGD: 1 ground V1": np.array([100.0, 120.0 + shift_s, 130.0, np.inf]),
                                                  "DARP: 2 ground V1": np.array([80.0, 90.0, 95.0, 99.0])})


def test_the_spread_figure_is_redrawn_only_when_its_times_change(tmp_path, monkeypatch):
    out = tmp_path / "mission_time_spread.png"
    assert plot_time_spread(_analysis(), out) == out
    drawn = out.read_bytes()
    assert drawn[:4] == b"\x89PNG"
    monkeypatch.setattr("matplotlib.figure.Figure.savefig",
                        lambda *a, **k: (_ for _ in ()).throw(AssertionError("redrew an unchanged figure")))
    assert plot_time_spread(_analysis(), out) == out
    monkeypatch.undo()
    assert plot_time_spread(_analysis(shift_s=5.0), out) == out
    assert out.read_bytes() != drawn
    assert plot_time_spread(SimpleNamespace(n_scenarios=4, spread={}), out) is None
