"""The front projections figure: the labels of the marked designs never overlap one another and
stay inside their panel (boxes measured by matplotlib's renderer on the figure as saved), and a
front figure of a study with sampled missions names which missions it shows."""
from __future__ import annotations

import itertools
from types import SimpleNamespace

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.text import Annotation, Text

from milpdesign.model.catalog import load_catalog
from milpdesign.model.front import Front, TypeDesign, evaluate_design
from milpdesign.model.objectives import OBJECTIVES
from milpdesign.model.resources import design_robot
from milpdesign.report import figures
from milpdesign.report.robust import risk_caption

CATALOG = load_catalog()


def _crowded_front() -> Front:
    """A staircase of 1 to 3 aerial_m V1 robots whose marked designs sit close together in every
    plane, two of them on the same design."""
    points = []
    for i in range(12):
        n, energy = 1 + i % 3, 60.0 + 2.0 * i
        types = {t: TypeDesign(n, "V1", design_robot(CATALOG, t, "V1", energy / n).battery, energy / n)
                 if t == "aerial_m" else TypeDesign(0) for t in CATALOG.robot_types}
        points.append(evaluate_design(CATALOG, ("AGD", "DARP")[i % 2], types, 1000.0 - 8.0 * i))
    return Front(OBJECTIVES, points)


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    front = _crowded_front()
    picks = {"cheapest": front.points[0], "lowest energy": front.points[0], "knee": front.points[1],
             "near-fastest": front.points[2], "fastest": front.points[3], "second": front.points[4]}
    saved = []
    real = figures._save

    def keep(fig, path, digest=None):
        saved.append(fig)
        return real(fig, path, digest)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(figures, "_save", keep)
        figures.plot_front_projections({"t": front}, tmp_path_factory.mktemp("front") / "f.png", annotate=picks,
                                       title="Co-design front, t")
    fig = saved[0]
    FigureCanvasAgg(fig)  # pyplot detached the closed figure from its canvas
    fig.canvas.draw()
    return fig, picks


def _box(annotation: Annotation, renderer):
    patch = annotation.get_bbox_patch()
    return patch.get_window_extent(renderer) if patch is not None else Text.get_window_extent(annotation, renderer)


def test_marked_design_labels_do_not_overlap_and_stay_in_their_panel(drawn):
    fig, picks = drawn
    renderer = fig.canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.get_xlabel()]
    assert len(panels) == 3
    for ax in panels:
        labels = [t for t in ax.texts if isinstance(t, Annotation)]
        # coinciding picks share one label
        assert sorted(n for t in labels for n in t.get_text().split(", ")) == sorted(picks)
        boxes = [_box(t, renderer) for t in labels]
        for a, b in itertools.combinations(boxes, 2):
            assert not a.overlaps(b), (ax.get_xlabel(), a, b)
        frame = ax.get_window_extent(renderer)
        for box in boxes:
            assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 and box.y1 <= frame.y1


def _result(scenarios: int, risk: dict):
    return SimpleNamespace(study=SimpleNamespace(uncertainty=SimpleNamespace(scenarios=scenarios)), risk=risk)


def test_front_figures_of_a_study_with_sampled_missions_name_their_risk_level():
    at_risk = SimpleNamespace(risk=0.9, needed=29, n_scenarios=32)
    assert risk_caption(_result(32, {"coverage 95%": at_risk}), "coverage 95%") == (
        "risk q = 0.9 (met in at least 29 of 32 sampled missions)")
    assert risk_caption(_result(32, {}), "coverage 95%").startswith("nominal missions, no risk level")
    assert risk_caption(_result(0, {}), "coverage 95%") == ""
