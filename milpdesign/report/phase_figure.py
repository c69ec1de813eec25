"""The phase-diagram figure: grid cells coloured by the class of their optimal design.

Cells are centred on the grid values (edges half-way between neighbours), class boundaries are
drawn as black lines, infeasible cells are hatched grey, and each cell carries the optimal
objective value when the grid is small enough to read it.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Patch, Rectangle

from milpdesign.decisions.phase import INFEASIBLE, PhaseDiagram, budget_text
from milpdesign.model.objectives import UNITS
from milpdesign.report.palette import class_colours

_INFEASIBLE_FACE = "#e6e6e6"
_ANNOTATE_MAX_CELLS = 120
_LABELS = {"area_km2": "area (km$^2$)", "coverage": "required coverage", "targets_required": "targets required",
           "delta": "detection confidence $\\delta$", "max_time_s": "time budget (s)",
           "max_cost_usd": "cost budget (USD)", "max_energy_wh": "energy budget (Wh)",
           "risk": "risk level q (fraction of missions met)"}


def _edges(values) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def plot_phase(diagram: PhaseDiagram, path: Path | str) -> Path:
    """Write the diagram's figure (1 axis: a strip; 2 axes: a grid) to ``path`` and return it."""
    grid = diagram.grid()
    if grid.ndim == 1:
        grid = grid[:, None]
    x_axis = diagram.axes[0]
    y_axis = diagram.axes[1] if len(diagram.axes) > 1 else None
    xe = _edges(x_axis.values)
    ye = _edges(y_axis.values) if y_axis else np.array([0.0, 1.0])
    classes = diagram.classes()
    colours = class_colours([k for k in classes if k != INFEASIBLE], diagram.classify)
    values = np.array([getattr(c.design, diagram.minimize) if c.design else np.nan for c in diagram.cells])
    values = values.reshape(grid.shape)

    fig, ax = plt.subplots(figsize=(8.0, 5.2 if y_axis else 2.6))
    for i in range(grid.shape[0]):
        for j in range(grid.shape[1]):
            label = grid[i, j]
            infeasible = label == INFEASIBLE
            ax.add_patch(Rectangle((xe[i], ye[j]), xe[i + 1] - xe[i], ye[j + 1] - ye[j],
                                   facecolor=_INFEASIBLE_FACE if infeasible else colours[label],
                                   hatch="///" if infeasible else None, edgecolor="white", lw=0.4))
            if grid.size <= _ANNOTATE_MAX_CELLS and not infeasible:
                ax.text((xe[i] + xe[i + 1]) / 2, (ye[j] + ye[j + 1]) / 2, f"{values[i, j]:,.0f}",
                        ha="center", va="center", fontsize=6.5, color="black")
    # Boundaries between cells of different class.
    for i in range(grid.shape[0]):
        for j in range(grid.shape[1]):
            if i + 1 < grid.shape[0] and grid[i, j] != grid[i + 1, j]:
                ax.plot([xe[i + 1]] * 2, [ye[j], ye[j + 1]], color="black", lw=1.6)
            if j + 1 < grid.shape[1] and grid[i, j] != grid[i, j + 1]:
                ax.plot([xe[i], xe[i + 1]], [ye[j + 1]] * 2, color="black", lw=1.6)
    ax.set_xlim(xe[0], xe[-1])
    ax.set_ylim(ye[0], ye[-1])
    ax.set_xticks(x_axis.values)
    ax.set_xticklabels([f"{v:g}" for v in x_axis.values], fontsize=8)
    ax.set_xlabel(_LABELS[x_axis.name])
    if y_axis:
        ax.set_yticks(y_axis.values)
        ax.set_yticklabels([f"{v:g}" for v in y_axis.values], fontsize=8)
        ax.set_ylabel(_LABELS[y_axis.name])
    else:
        ax.set_yticks([])
    handles = [Patch(facecolor=colours[c], label=c) for c in classes if c != INFEASIBLE]
    if INFEASIBLE in classes:
        handles.append(Patch(facecolor=_INFEASIBLE_FACE, hatch="///", label=INFEASIBLE))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False,
              title=diagram.classify, title_fontsize=8)
    budgets = ", ".join(budget_text(k, v) for k, v in diagram.budgets.items())
    varied = " and ".join(a.title for a in diagram.axes)
    ax.set_title(f"{diagram.study}: least {diagram.minimize.split('_')[0]} ({UNITS[diagram.minimize]}) per cell"
                 + (f", {budgets}" if budgets else "") + f"\ntask \"{diagram.task}\" with {varied} varied",
                 fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
