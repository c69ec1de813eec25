"""Figure for the dual query: the best coverage reachable against the cost budget, per time budget.

Each curve is the exact step function of :func:`milpdesign.decisions.dual_query.reachable_curve` (one
step per cost at which some design covers more within the time budget), read from the results store.
:func:`~milpdesign.decisions.dual_query.reachable_coverage` is the value (what the report's sentence
reads), :func:`plot_reachable` draws it.
"""
from __future__ import annotations

from pathlib import Path

from milpdesign.decisions.dual_query import ReachableCoverage
from milpdesign.report.figures import _save, drawn_from, inputs_digest, pyplot
from milpdesign.report.palette import FRONT_COLOURS


def plot_reachable(reach: ReachableCoverage, out: Path | str) -> Path:
    """Coverage reachable vs cost budget, one curve per time budget; writes ``out`` (PNG), unless
    it was drawn from the same curves (``figures.drawn_from``)."""
    digest = inputs_digest("reachable coverage", reach.task, list(reach.maps), reach.required,
                           [[t, costs.tolist(), values.tolist()] for t, (costs, values) in reach.curves.items()])
    if drawn_from(out, digest):
        return Path(out)
    fig, ax = pyplot().subplots(figsize=(6.4, 4.0))
    right = max((float(costs[-1]) for costs, _ in reach.curves.values() if len(costs)), default=0.0)
    for i, (time_s, (costs, values)) in enumerate(reach.curves.items()):
        if not len(costs):
            continue
        # extend the last step to the right edge: more money buys no more coverage in this time
        xs, ys = [*costs, right * 1.08], [*values, values[-1]]
        ax.step(xs, [100 * y for y in ys], where="post", color=FRONT_COLOURS[i % len(FRONT_COLOURS)], lw=1.6,
                label=f"time budget {time_s:,.0f} s")
    ax.axhline(100 * reach.required, color="grey", ls="--", lw=0.8)
    ax.text(0.01, 100 * reach.required, f"required {reach.required:.0%}", va="bottom", ha="left", fontsize=8,
            color="grey", transform=ax.get_yaxis_transform())
    ax.set_xlabel("cost budget (USD)")
    ax.set_ylabel("best coverage reachable (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title(f"Most coverage of {', '.join(reach.maps)} reachable within a cost and a time budget", fontsize=9)
    fig.tight_layout()
    return _save(fig, out, digest)
