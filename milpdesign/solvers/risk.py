"""Risk-aware design tables: the time budget and batteries that meet a task in a fraction q of the
sampled missions (sample average approximation of the chance-constrained co-design problem).

A design (planner, fleet, time budget T, battery energy E_t per robot type) meets mission s when
the fleet reaches the task by T in that mission (``tau_s <= T``) and every robot's battery holds
what it draws up to ``tau_s`` (``e_{s,t} <= E_t`` for each type t in the fleet). It meets the
task at risk level q when it meets at least ``k = ceil(q N)`` of the N missions. Cost and energy
grow with every E_t and time is T, so for one (planner, fleet) the designs worth considering are
the Pareto-minimal vectors (T, E) over all sets S of k missions, with T = max_{s in S} tau_s and
E_t = max_{s in S} e_{s,t} (a larger S only raises the maxima). :func:`chance_candidates`
computes exactly those vectors; :func:`risk_design_table` writes one design-table row per vector,
so every solver of milpdesign.solvers, unchanged, picks (T, E) and the fleet jointly and the front
is exact over the N samples (the MILP's one binary per row is one binary per candidate set of
successful missions). q = 1 is the worst case over the samples (one row per design).

Exact per-row method. For each candidate T (a mission time, ascending) keep the missions with
``tau_s <= T``; for every combination of thresholds of all but the last fleet type (values the
kept missions take), the last type's battery is the k-th smallest of its energies over the kept
missions under those thresholds. The k-th smallest is non-increasing in every threshold, so a
combination is Pareto-minimal iff raising any one threshold to it from the next smaller value
strictly lowers the k-th smallest (otherwise the smaller threshold gives the same or a better
vector); across T a final pairwise filter removes vectors a smaller T matches. O(N^m log N) for
m types in the fleet (m <= 3 in the paper's catalog). The tests check it against enumerating
every set of k missions.

Confidence. The success rate of a design over N missions is a sample proportion:
:func:`wilson_interval` gives its 95 % Wilson score interval, and
:func:`milpdesign.model.uncertainty.min_scenarios` the N below which a q-level front cannot be
told from a less reliable one.
"""
from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pandas as pd

from milpdesign.model.problem import design_table_columns
from milpdesign.model.uncertainty import CONFIDENCE

_REL_TOL = 1e-9  # a front point's time and capacities against mission values (float round trips)


def needed_successes(risk: float, n_scenarios: int) -> int:
    """k = ceil(q N): the missions a design must meet at risk level q (at least 1).

    >>> needed_successes(0.9, 32), needed_successes(0.5, 32), needed_successes(1.0, 32)
    (29, 16, 32)
    """
    if not 0.0 < risk <= 1.0:
        raise ValueError(f"risk must be in (0, 1], got {risk}")
    return max(1, math.ceil(risk * n_scenarios - 1e-9))


def _pareto_minimal(points: np.ndarray) -> np.ndarray:
    """The distinct rows of ``points`` no other row weakly dominates (all <=, one <), sorted."""
    points = np.unique(points, axis=0)  # sorted lexicographically: a row is dominated only by earlier rows
    if len(points) <= 1:
        return points
    le = np.all(points[:, None, :] <= points[None, :, :], axis=2)  # le[a, b]: a weakly below b
    np.fill_diagonal(le, False)
    return points[~le.any(axis=0)]


def chance_candidates(times_s: np.ndarray, energies_wh: np.ndarray, k: int) -> np.ndarray:
    """The Pareto-minimal (T, E_1, ..., E_m) over all sets of ``k`` missions (module docstring).

    ``times_s`` (N,) mission times (inf: not met), ``energies_wh`` (N, m) each fleet type's
    energy per mission (m >= 1). Returns an array (candidates, 1 + m), empty when fewer than
    ``k`` missions are met.

    >>> chance_candidates(np.array([10.0, 20.0, 30.0]), np.array([[3.0], [1.0], [2.0]]), 2).tolist()
    [[20.0, 3.0], [30.0, 2.0]]
    """
    times_s = np.asarray(times_s, float)
    energies_wh = np.asarray(energies_wh, float).reshape(len(times_s), -1)
    m = energies_wh.shape[1]
    met = np.isfinite(times_s) & np.all(np.isfinite(energies_wh), axis=1)
    t, e = times_s[met], energies_wh[met]
    if len(t) < k or k < 1:
        return np.empty((0, 1 + m))
    found = []
    for T in np.unique(t):
        kept = e[t <= T]
        if len(kept) < k:
            continue
        if m == 1:
            found.append([T, np.partition(kept[:, 0], k - 1)[k - 1]])
            continue
        grids = [np.unique(kept[:, j]) for j in range(m - 1)]
        shape = tuple(len(g) for g in grids)
        combos = np.stack(np.meshgrid(*grids, indexing="ij"), axis=-1).reshape(-1, m - 1)
        admitted = np.all(kept[None, :, :m - 1] <= combos[:, None, :], axis=2)
        last = np.where(admitted, kept[None, :, m - 1], np.inf)
        kth = np.partition(last, k - 1, axis=1)[:, k - 1].reshape(shape)
        minimal = np.isfinite(kth)
        for axis in range(m - 1):  # strict decrease from the next smaller threshold along every axis
            previous = np.concatenate([np.full_like(np.take(kth, [0], axis=axis), np.inf),
                                       np.delete(kth, -1, axis=axis)], axis=axis)
            minimal &= kth < previous
        for index in zip(*np.nonzero(minimal)):
            found.append([T, *(grids[j][index[j]] for j in range(m - 1)), kth[index]])
    return _pareto_minimal(np.array(found, float).reshape(-1, 1 + m))


def risk_design_table(scenario_tables, risk: float, robot_types) -> pd.DataFrame:
    """The design table at risk level ``risk`` from a :class:`milpdesign.tables.risk_table.ScenarioTables`:
    per (planner, fleet) of its nominal table, in order, one feasible row per Pareto-minimal
    (time budget, batteries) meeting ``ceil(q N)`` missions, or one infeasible row saying how many
    missions the fleet meets and the most common reason of the others."""
    n = scenario_tables.n_scenarios
    k = needed_successes(risk, n)
    times, energies = scenario_tables.times_s(), scenario_tables.energies_wh(robot_types)
    reasons = np.column_stack([t["reason"].to_numpy(object) for t in scenario_tables.tables])
    rows = []
    for r, nominal in enumerate(scenario_tables.nominal.to_dict("records")):
        base = {"planner": nominal["planner"]}
        for t in robot_types:
            base[f"n_{t}"], base[f"actuation_{t}"] = nominal[f"n_{t}"], nominal[f"actuation_{t}"]
        present = [j for j, t in enumerate(robot_types) if nominal[f"n_{t}"] > 0]
        candidates = chance_candidates(times[r], energies[r][:, present], k)
        for T, *battery in candidates:
            energy = {f"energy_wh_{t}": 0.0 for t in robot_types}
            energy.update({f"energy_wh_{robot_types[j]}": float(e) for j, e in zip(present, battery)})
            rows.append({**base, "feasible": True, "time_s": float(T), **energy, "reason": ""})
        if not len(candidates):
            met = int(np.isfinite(times[r]).sum())
            why = Counter(x for x in reasons[r] if x).most_common(1)
            finite = energies[r][np.isfinite(energies[r]).all(axis=1)]
            energy = {f"energy_wh_{t}": (float(finite[:, j].max()) if len(finite) else math.nan)
                      if j in present else 0.0 for j, t in enumerate(robot_types)}
            rows.append({**base, "feasible": False, "time_s": math.inf, **energy,
                         "reason": f"meets the task in {met} of {n} missions, {k} needed at risk {risk:g}"
                                   + (f" (most often: {why[0][0]})" if why else "")})
    table = pd.DataFrame(rows, columns=design_table_columns(robot_types))
    return table.astype({"feasible": bool, "time_s": float, **{f"n_{t}": int for t in robot_types},
                         **{f"energy_wh_{t}": float for t in robot_types}})


def design_row(scenario_tables, point) -> int:
    """The nominal-table row of a front point's (planner, fleet)."""
    table = scenario_tables.nominal
    match = table["planner"].to_numpy() == point.planner
    for t, d in point.types.items():
        match &= table[f"n_{t}"].to_numpy() == d.count
        if d.count:
            match &= table[f"actuation_{t}"].to_numpy() == d.actuation
    rows = np.flatnonzero(match)
    if len(rows) != 1:
        raise ValueError(f"{point.planner} {point.fleet_label}: {len(rows)} rows of the design table match")
    return int(rows[0])


def mission_success(scenario_tables, point, robot_types) -> np.ndarray:
    """(N,) whether the front point (its planner, fleet, time budget and battery capacities) meets
    each sampled mission: reached by ``point.time_s`` with every type's energy within its capacity."""
    r = design_row(scenario_tables, point)
    times = scenario_tables.times_s()[r]
    ok = times <= point.time_s * (1 + _REL_TOL)
    energies = scenario_tables.energies_wh(robot_types)[r]
    for j, t in enumerate(robot_types):
        d = point.types.get(t)
        if d is not None and d.count:
            ok &= energies[:, j] <= d.capacity_wh * (1 + _REL_TOL)
    return ok


def wilson_interval(successes: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval of a success probability from ``successes`` of ``n`` trials.

    >>> [round(v, 4) for v in wilson_interval(29, 32)]
    [0.7578, 0.9676]
    """
    if n <= 0:
        return 0.0, 1.0
    from statistics import NormalDist
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)
