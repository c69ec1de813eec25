"""Figure for the dual query: the best coverage reachable against the cost budget, per time budget.

Each curve is the exact step function of :func:`milpdesign.dual_query.reachable_curve` (one step
per cost at which some design covers more within the time budget), read from the results store.
"""
from __future__ import annotations

from pathlib import Path

from ..catalog import Catalog
from ..dual_query import load_design_runs, reachable_curve
from ..study import Study
from .figures import FRONT_COLOURS, _save, plt

TIME_BUDGETS_S = (300.0, 600.0, 1200.0)


def plot_reachable_coverage(study: Study, catalog: Catalog, out: Path | str, *, time_budgets_s=TIME_BUDGETS_S,
                            cache_dir=None, task=None) -> Path:
    """Coverage reachable vs cost budget on ``task`` (default the study's first), one curve per time
    budget; writes ``out`` (PNG) and returns its path."""
    task = task or study.tasks[0]
    from ..runner import open_store

    with open_store(cache_dir) as store:
        runs = load_design_runs(study, catalog, store, "coverage", task)
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    right = 0.0
    curves = []
    for time_s in time_budgets_s:
        costs, values = reachable_curve(runs, catalog, time_s)
        curves.append((time_s, costs, values))
        if len(costs):
            right = max(right, float(costs[-1]))
    for i, (time_s, costs, values) in enumerate(curves):
        if not len(costs):
            continue
        # extend the last step to the right edge: more money buys no more coverage in this time
        xs, ys = [*costs, right * 1.08], [*values, values[-1]]
        ax.step(xs, [100 * y for y in ys], where="post", color=FRONT_COLOURS[i % len(FRONT_COLOURS)], lw=1.6,
                label=f"time budget {time_s:,.0f} s")
    ax.set_xlabel("cost budget (USD)")
    ax.set_ylabel("best coverage reachable (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    maps = ", ".join(dict.fromkeys(q.map for q in runs.requirements))
    ax.set_title(f"Most coverage of {maps} reachable within a cost and a time budget", fontsize=9)
    fig.tight_layout()
    return _save(fig, out)
