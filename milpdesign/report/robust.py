"""The price of robustness: fronts at several risk levels, which nominal designs fail and why, the
spread of mission time per design, and what redundancy, replanning and heterogeneity buy (studies
with ``[uncertainty] scenarios > 0``); and the fault-tolerant front of a task with
``tolerate_failures`` beside its nominal one. Values from :mod:`milpdesign.decisions.robust`,
words here.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from milpdesign.decisions.robust import FAIL_LEVEL, RISK_LEVELS, FaultAnalysis, RiskAssessment, RobustAnalysis
from milpdesign.model.front import Front
from milpdesign.model.study import Study
from milpdesign.model.uncertainty import CONFIDENCE
from milpdesign.report.figures import DIGEST_KEY, drawn_from, inputs_digest

SPREAD_FIGURE = "mission_time_spread.png"


def risk_lines(assessment: RiskAssessment, front: Front) -> str:
    """Per front design: missions met of N and the success rate's interval (the CLI's text). Without
    the assessment's warning: it went to the log (stderr) when the table was built (decisions.robust)."""
    lo_hi = ", ".join(f"{s}/{assessment.n_scenarios} [{lo:.2f}, {hi:.2f}]"
                      for s, (lo, hi) in zip(assessment.successes, assessment.intervals))
    return (f"risk {assessment.risk:g}: every design meets at least {assessment.needed} of "
            f"{assessment.n_scenarios} sampled missions; missions met and {CONFIDENCE:.0%} Wilson interval "
            f"of the success rate, in front order: {lo_hi}")


def risk_caption(result, front_label: str) -> str:
    """Which missions a figure of the front ``front_label`` (a task or comparison of ``result``, a
    ``StudyResult``) shows: the risk level it was solved at, else, in a study with sampled
    missions, the nominal ones; "" in a study without sampled missions."""
    if front_label in result.risk:
        a = result.risk[front_label]
        return f"risk q = {a.risk:g} (met in at least {a.needed} of {a.n_scenarios} sampled missions)"
    if result.study.uncertainty.scenarios:
        return "nominal missions, no risk level (one deterministic run per design)"
    return ""


def plot_time_spread(analysis: RobustAnalysis, out: Path) -> Path | None:
    """Mission time over the sampled missions per q = FAIL_LEVEL front design (a strip per design,
    failed missions at the right edge); None when that front is empty. Not redrawn when ``out`` was
    drawn from the same times (``figures.drawn_from``)."""
    if not analysis.spread:
        return None
    digest = inputs_digest("mission time spread", {k: t.tolist() for k, t in analysis.spread.items()},
                           list(analysis.spread), analysis.n_scenarios, FAIL_LEVEL)
    if drawn_from(out, digest):
        return out
    import matplotlib
    from matplotlib.figure import Figure

    del matplotlib
    labels = list(analysis.spread)
    fig = Figure(figsize=(8.0, 0.35 * len(labels) + 1.4))
    ax = fig.subplots()
    finite = np.concatenate([t[np.isfinite(t)] for t in analysis.spread.values()])
    edge = float(finite.max()) * 1.08 if len(finite) else 1.0
    for y, label in enumerate(labels):
        t = analysis.spread[label]
        met = np.isfinite(t)
        ax.plot(t[met], np.full(met.sum(), y), "|", color="tab:blue", markersize=9)
        if met.any():
            ax.plot([np.median(t[met])], [y], "o", color="tab:blue", markersize=4)
        if (~met).any():
            ax.plot([edge], [y], "x", color="tab:red")
            ax.annotate(f"{int((~met).sum())} failed", (edge, y), xytext=(6, -3), textcoords="offset points",
                        fontsize=7, color="tab:red")
    ax.set_yticks(range(len(labels)), labels, fontsize=7)
    ax.set_xlabel("mission time over the sampled missions (s); dot: median, x: missions not met")
    ax.set_title(f"Spread of mission time, front at risk {FAIL_LEVEL:g} ({analysis.n_scenarios} missions)",
                 fontsize=9)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110, metadata={DIGEST_KEY: digest})
    return out


def _label(point) -> str:
    return f"{point.planner}: {point.fleet_label}"


def _front_table(analysis: RobustAnalysis) -> list[str]:
    lines = ["| risk q | designs | cheapest (USD) | fastest (s) | least energy (Wh) | cheapest design |",
             "|---|---|---|---|---|---|"]
    for level, front in analysis.risk_fronts.items():
        if front is None or not front.points:
            lines.append(f"| {level:g} | 0 | - | - | - | no design meets the task |")
            continue
        cheapest = min(front.points, key=lambda p: (p.cost_usd, p.time_s))
        lines.append(f"| {level:g} | {len(front.points)} | {cheapest.cost_usd:,.0f} | "
                     f"{min(p.time_s for p in front.points):,.1f} | {min(p.energy_wh for p in front.points):,.1f} | "
                     f"{_label(cheapest)} ({cheapest.time_s:,.1f} s) |")
    return lines


def _cheapest(front) -> str:
    if front is None or not front.points:
        return "no design"
    p = min(front.points, key=lambda p: (p.cost_usd, p.time_s))
    return f"{p.cost_usd:,.0f} USD ({_label(p)}, {p.time_s:,.1f} s)"


def _replanning_lines(a: RobustAnalysis) -> list[str]:
    r = a.replanning
    lines = ["### What replanning buys", "",
             "The same missions flown without replanning (a robot that drops out leaves its part uncovered): the "
             "fronts at each q solved over them, beside those with replanning.", "",
             "| risk q | designs, replanning | cheapest, replanning | designs, without | cheapest, without |",
             "|---|---|---|---|---|"]
    for level, front in a.risk_fronts.items():
        other = r.fronts_without.get(level)
        lines.append(f"| {level:g} | {len(front.points) if front else 0} | {_cheapest(front)} | "
                     f"{len(other.points) if other else 0} | {_cheapest(other)} |")
    if r.designs:
        lines += ["", f"The {len(r.designs)} design{'s' if len(r.designs) != 1 else ''} of the q = {FAIL_LEVEL:g} "
                  "front, each with its time budget and batteries, flown in the same missions with and without "
                  "replanning:", "",
                  "| design | cost (USD) | time budget (s) | missions met, replanning | without replanning |",
                  "|---|---|---|---|---|"]
        lines += [f"| {v.label} | {v.cost_usd:,.0f} | {v.time_s:,.1f} | {v.met}/{v.n} | {v.met_without}/{v.n} |"
                  for v in sorted(r.designs, key=lambda v: v.cost_usd)]
        below = sum(v.met_without < math.ceil(FAIL_LEVEL * v.n - 1e-9) for v in r.designs)
        lines += ["", f"Without replanning {below} of these {len(r.designs)} designs would fall below "
                  f"q = {FAIL_LEVEL:g}."]
    return lines


FAIL_ROWS = 15  # failing nominal designs listed (the report says 'the first 15 of N')


def render_robust_section(study: Study, a: RobustAnalysis, out_dir: Path) -> list[str]:
    """The README section "Robustness" (markdown lines) and its figure in ``out_dir``, from the
    analysis :func:`milpdesign.decisions.robust.robust_analysis` computed."""
    u = study.uncertainty
    lines = ["## Robustness: fronts that hold in a fraction q of the missions", "",
             f"Every run was also flown in {a.n_scenarios} sampled missions (seed {u.seed}). "
             "What the missions vary: " + "; ".join(filter(None, [
                 f"starts displaced up to {u.start_jitter_m:g} m (known to the planner)" if u.start_jitter_m else "",
                 "speed factors " + ", ".join(f"{k} {lo:g}-{hi:g}" for k, (lo, hi) in u.speed_factor.items())
                 if u.speed_factor else "",
                 "power factors " + ", ".join(f"{k} {lo:g}-{hi:g}" for k, (lo, hi) in u.power_factor.items())
                 if u.power_factor else "",
                 "dropouts per hour " + ", ".join(f"{k} {r:g}" for k, r in u.dropout_per_hour.items())
                 if u.dropout_per_hour else "",
                 "targets placed anew per mission" if u.resample_targets else ""])) + ". "
             "Plans see the starts and the fleet only; wind, power draw and failures perturb execution, and "
             + ("a robot that drops out stops covering while the survivors re-plan what is left uncovered "
                "and fly on from where they are (replanning). " if a.replanning is not None else
                "a robot that drops out stops covering (no replanning). ")
             + "A design meets the task at risk q when, "
             "in at least ceil(q N) missions, its fleet reaches it within the design's time budget with the "
             "batteries it carries (time budget and batteries chosen jointly, exactly over the N samples).", ""]
    lines += ["### Fronts at q = " + ", ".join(f"{q:g}" for q in RISK_LEVELS), "", *_front_table(a), ""]
    lines.append(f"Nominal front (one deterministic run per design): {len(a.nominal.points)} designs, the cheapest "
                 f"{min(p.cost_usd for p in a.nominal.points):,.0f} USD." if a.nominal.points else "")
    for level, assessment in a.assessments.items():
        rates = [s / assessment.n_scenarios for s in assessment.successes]
        lo = min(i[0] for i in assessment.intervals)
        spread = (f"success rate {rates[0]:.2f} for every design" if f"{min(rates):.2f}" == f"{max(rates):.2f}"
                  else f"success rates {min(rates):.2f}-{max(rates):.2f}")
        lines.append(f"- q = {level:g}: every design meets at least {assessment.needed} of {assessment.n_scenarios} "
                     f"missions ({spread}; the lowest {CONFIDENCE:.0%} "
                     f"Wilson bound {lo:.2f})." + (f" Warning: {assessment.warning}." if assessment.warning else ""))
    if a.replanning is not None:
        lines += ["", *_replanning_lines(a)]
    failing = [v for v in a.verdicts if v.met < math.ceil(FAIL_LEVEL * v.n - 1e-9)]
    lines += ["", f"### Nominal designs that fail at q = {FAIL_LEVEL:g}", "",
              f"{len(failing)} of the {len(a.verdicts)} nominal-front designs meet fewer than "
              f"{math.ceil(FAIL_LEVEL * a.n_scenarios - 1e-9)} of the {a.n_scenarios} missions with their own time "
              "budget and batteries (a failed mission is put down to dropout when a robot stopped before the "
              "mission would have ended, otherwise to wind and power draw)"
              + (f"; the first {FAIL_ROWS} of {len(failing)}, cheapest first:" if len(failing) > FAIL_ROWS
                 else ":"), ""]
    if failing:
        lines += ["| design | cost (USD) | time budget (s) | missions met | failed: dropout | failed: wind/power |",
                  "|---|---|---|---|---|---|"]
        for v in sorted(failing, key=lambda v: v.cost_usd)[:FAIL_ROWS]:
            lines.append(f"| {v.label} | {v.cost_usd:,.0f} | {v.time_s:,.1f} | {v.met}/{v.n} | {v.failed_dropout} | "
                         f"{v.failed_wind} |")
        lines.append("")
    figure = plot_time_spread(a, out_dir / SPREAD_FIGURE)
    if figure is not None:
        lines += [f"![mission time spread]({SPREAD_FIGURE})", "",
                  f"Mission time of each q = {FAIL_LEVEL:g} front design over the {a.n_scenarios} missions: the "
                  "design's time budget is the time the missions it must meet stay within.", ""]
    lines += ["### What redundancy and heterogeneity buy", "",
              "| robots in the fleet | nominal-front designs | of them failing at q = "
              f"{FAIL_LEVEL:g} |", "|---|---|---|"]
    lines += [f"| {n} | {total} | {bad} |" for n, total, bad in a.redundancy]
    lines += ["", "Share of front designs that mix robot types: " + ", ".join(
        f"q = {q:g}: {share:.0%}" for q, share in a.mixed_share.items()) + ".", ""]
    return lines


def _tolerance_row(v) -> str:
    finite = math.isfinite(v.tolerant_time_s)
    extra = f"{v.tolerant_time_s / v.nominal_time_s:.2f} x" if finite else "does not tolerate"
    return (f"| {v.label} | {v.cost_usd:,.0f} | {v.nominal_time_s:,.1f} | "
            f"{v.tolerant_time_s:,.1f} | {extra} | {v.critical or '-'} |")


FRAGILE_ROWS = 15  # nominal designs that do not tolerate the loss, listed cheapest first


def render_fault_section(a: FaultAnalysis) -> list[str]:
    """The README section "Fault tolerance" (markdown lines) from
    :func:`milpdesign.decisions.robust.fault_analysis`."""
    robots = "one robot" if a.k == 1 else f"any {a.k} robots"
    lines = [f"## Fault tolerance: fleets that finish without {robots}", "",
             f"Task {a.task!r} must still be met when {robots} of the fleet "
             f"{'fails' if a.k == 1 else 'fail together'}, at 0, T/4, T/2 or 3T/4 of the design's nominal mission "
             "time T; "
             "the survivors re-plan the uncovered remainder with the design's planner and fly on from where they are. "
             f"A design's time budget and batteries are the worst over its {a.k}-robot failure cases "
             f"(exact over that set; {a.cases:,} cases flown in all). "
             + ("A single robot cannot tolerate its own loss." if a.k == 1
                else f"A fleet of {a.k} robots or fewer cannot tolerate the loss."), ""]

    def summary(front):
        if not front.points:
            return "no design"
        cheapest = min(front.points, key=lambda p: (p.cost_usd, p.time_s))
        fastest_s = min(p.time_s for p in front.points)
        return (f"{len(front.points)} designs, the cheapest {cheapest.cost_usd:,.0f} USD "
                f"({cheapest.planner}: {cheapest.fleet_label}), the fastest {fastest_s:,.1f} s")
    lines += ["| front | designs |", "|---|---|", f"| nominal (no failure) | {summary(a.nominal)} |",
              f"| tolerating {robots} | {summary(a.tolerant)} |", ""]
    if a.designs:
        lines += ["Each fault-tolerant front design: its time without failures, its worst time over the failure "
                  "cases (the time budget it carries) and the critical case, the failure that sets it:", "",
                  "| design | cost (USD) | nominal time (s) | worst time (s) | ratio | critical failure |",
                  "|---|---|---|---|---|---|"]
        lines += [_tolerance_row(v) for v in sorted(a.designs, key=lambda v: v.cost_usd)]
        lines.append("")
    if a.fragile:
        one = len(a.fragile) == 1
        lines += [f"The {len(a.fragile)} nominal-front design{'' if one else 's'} (of {len(a.nominal.points)}) that "
                  f"{'does' if one else 'do'} not tolerate the loss"
                  + (f"; the first {FRAGILE_ROWS} of {len(a.fragile)}, cheapest first:" if len(a.fragile) > FRAGILE_ROWS
                     else ", cheapest first:"), "",
                  "| design | cost (USD) | nominal time (s) | failing case |", "|---|---|---|---|"]
        lines += [f"| {v.label} | {v.cost_usd:,.0f} | {v.nominal_time_s:,.1f} | {v.critical or 'too few robots'} |"
                  for v in sorted(a.fragile, key=lambda v: v.cost_usd)[:FRAGILE_ROWS]]
        lines.append("")
    return lines
