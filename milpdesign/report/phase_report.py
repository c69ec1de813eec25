"""``reports/phase/README.md``: robotics phase diagrams on the case-study settings.

Three diagrams (DIAGRAMS), each one :func:`milpdesign.decisions.phase.phase` call made by the job
(``milpdesign.api.jobs``); the figures and ``phase.csv`` go in a sub-folder per diagram:

1. Case Study I: area x required coverage at a 900 s time budget, least cost;
2. Case Study I: area x time budget at the task's 95 % coverage, least cost (same maps: no new runs);
3. Case Study IV, Task 2 on map M2: targets required x detection confidence, least cost at 900 s.
"""
from __future__ import annotations

from pathlib import Path

from milpdesign.decisions.phase import PhaseDiagram, describe
from milpdesign.model.text import csv_safe_frame, md
from milpdesign.report.phase_figure import plot_phase

# (folder, title, study, task, axes, fixed budgets)
DIAGRAMS = (
    ("area_coverage", "Case Study I: area x required coverage (time budget 900 s)", "cs1", None,
     ("area_km2=0.05:1.0:6", "coverage=0.85:0.99:8"), {"max_time_s": 900.0}),
    ("area_time", "Case Study I: area x time budget (coverage 95 %)", "cs1", None,
     ("area_km2=0.05:1.0:6", "max_time_s=200:1200:6"), {}),
    ("detection", "Case Study IV, Task 2 on M2: targets required x detection confidence (time budget 900 s)",
     "cs4", "2", ("targets_required=1:5:5", "delta=0.5:0.99:8"), {"max_time_s": 900.0}),
)


def write_phase_diagram(diagram: PhaseDiagram, out_dir) -> dict:
    """``phase.csv`` (one row per cell), ``phase.png`` and ``README.md`` (the summary) in ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out_dir / "phase.csv", "figure": out_dir / "phase.png", "summary": out_dir / "README.md"}
    csv_safe_frame(diagram.to_frame()).to_csv(paths["csv"], index=False, float_format="%.6g")
    plot_phase(diagram, paths["figure"])
    paths["summary"].write_text(f"# Phase diagram: {md(diagram.study)}\n\n![phase diagram](phase.png)\n\n"
                                f"{describe(diagram)}\n")
    return paths


def write_phase_report(diagrams: dict[str, PhaseDiagram], reports_dir: Path | str) -> Path:
    """Write the report of the computed ``diagrams`` (folder of DIAGRAMS -> its diagram); returns its path."""
    out = Path(reports_dir) / "phase"
    sections = []
    for folder, title, study_name, task_name, specs, budgets in DIAGRAMS:
        diagram = diagrams[folder]
        write_phase_diagram(diagram, out / folder)
        command = (f"milpdesign phase {study_name}" + (f" --task {task_name}" if task_name else "")
                   + "".join(f" --vary {s}" for s in specs)
                   + "".join(f" --{k.replace('_', '-')} {v:g}" for k, v in budgets.items()))
        sections += [f"## {title}", "", f"![{title}]({folder}/phase.png)", "", describe(diagram), "",
                     f"Reproduce: `{command} --out {folder}`; cells in [`{folder}/phase.csv`]({folder}/phase.csv).",
                     ""]
    text = "\n".join([
        "# Robotics phase diagrams",
        "",
        "Which kind of fleet is optimal, as the mission changes: each cell of a grid over task parameters is "
        "one co-design query (the least-cost design meeting the task within the budgets, answered by the "
        "MILP on the design table of that cell), coloured by the fleet mix of its answer. Black lines are "
        "class boundaries, hatched cells have no feasible design, numbers are the optimal cost in USD. "
        "Area varies by scaling the study's map with its aspect ratio kept; every other parameter "
        "re-queries the stored simulations. The idea is the closing outlook of the paper \"Task-Driven "
        "Co-Design of Heterogeneous Multi-Robot Systems\".",
        "",
        *sections,
    ])
    out.mkdir(parents=True, exist_ok=True)
    path = out / "README.md"
    path.write_text(text.rstrip() + "\n")
    return path
