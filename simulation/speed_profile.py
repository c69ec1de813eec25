"""Minimum-time speed profile along a sampled path, in the squared speed b = v^2.

Problem (path coordinate s, samples s_0 < ... < s_{n-1}, interval lengths ds_i):

    minimise   T = sum_i 2 ds_i / (v_i + v_{i+1})          (constant acceleration per interval)
    subject to 0 <= b_i <= b_max_i                          (speed, lateral-acceleration, turn-rate
                                                              and stop limits, see speed_limit_sq)
               |b_{i+1} - b_i| <= 2 a_lon ds_i              (|dv/dt| <= a_lon: b is linear in s
                                                              at constant acceleration)

Because b is linear in s at constant acceleration, and b_max is constant on each path segment
(with the stricter value at joins), a profile feasible at the samples is feasible on the whole
path. The problem is that of Verscheure et al., "Time-optimal path tracking for robots: a convex
optimization approach", IEEE TAC 54(10), 2009, without torque limits.

Two interchangeable backends solve it:

- ``forward_backward`` (default): the exact solution. The feasible set is a lattice whose
  largest element is the optimum (T decreases in every b_i), and the largest element is
  min(forward pass, backward pass). Each pass b_{i+1} = min(b_max_{i+1}, b_i + 2 a ds_i)
  unrolls to b_i = S_i + min_{j <= i}(b_max_j - S_j) with S the cumulative sum of 2 a ds,
  i.e. one ``np.minimum.accumulate``: O(n), no Python loop.
- ``casadi``: the convex program solved by IPOPT, the reference. Deviation from the reference
  form: the objective sum 2 ds / (sqrt(b_i) + sqrt(b_{i+1})) has an unbounded gradient at b = 0
  (every stop), so we add c_i with c_i^2 <= b_i (convex) and minimise sum 2 ds / (c_i + c_{i+1}),
  smooth for c > 0, which the interior-point iterates keep; at the optimum c_i = sqrt(b_i).
  The answer is then lowered to the nearest exactly feasible profile (IPOPT's tolerance).
  It gives the same traversal time as forward_backward to 1e-6 % at several thousand times its
  cost (docs/performance.md, benchmarks/bench_executor.py); hence forward_backward is the default.

- ``cvxpy``: the same convex program (same c_i^2 <= b_i lift) written in disciplined convex form,
  sum 2 ds inv_pos(c_i + c_{i+1}), solved by Clarabel: an independent second solver of the
  reference problem, used to cross-check the other two in the tests. Also slow (interior point).

Example:
    >>> import numpy as np
    >>> b = max_speed_sq_profile(np.full(4, 1.0), np.array([0.0, 100.0, 100.0, 100.0, 0.0]), 2.0)
    >>> [round(float(x), 6) for x in b]
    [0.0, 4.0, 8.0, 4.0, 0.0]
"""
from __future__ import annotations

import numpy as np

from simulation.optional import require

BACKENDS = ("forward_backward", "casadi", "cvxpy")


def speed_limit_sq(kappa_abs_per_m: np.ndarray, v_max_mps: float, a_lat_max_mps2: float,
                   turn_rate_max_radps: float) -> np.ndarray:
    """Largest admissible b = v^2 at each sample: min(v_max^2, a_lat / |k|, (turn_rate / |k|)^2)."""
    kappa = np.asarray(kappa_abs_per_m, dtype=float)
    with np.errstate(divide="ignore"):
        inverse = np.where(kappa > 0.0, 1.0 / np.maximum(kappa, 1e-300), np.inf)
    return np.minimum(v_max_mps ** 2, np.minimum(a_lat_max_mps2 * inverse, (turn_rate_max_radps * inverse) ** 2))


def forward_backward(interval_m: np.ndarray, b_max: np.ndarray, a_lon_max_mps2: float) -> np.ndarray:
    """Exact maximal feasible b (hence minimum time), vectorised forward and backward passes."""
    reach = 2.0 * a_lon_max_mps2 * np.asarray(interval_m, dtype=float)
    forward_sum = np.concatenate([[0.0], np.cumsum(reach)])
    forward = forward_sum + np.minimum.accumulate(b_max - forward_sum)
    backward_sum = forward_sum[-1] - forward_sum  # sum of reach from sample i to the end
    backward = backward_sum + np.minimum.accumulate((b_max - backward_sum)[::-1])[::-1]
    return np.clip(np.minimum(forward, backward), 0.0, b_max)


def casadi_ipopt(interval_m: np.ndarray, b_max: np.ndarray, a_lon_max_mps2: float,
                 tol: float = 1e-9) -> np.ndarray:
    """The same optimum from the convex program solved by IPOPT (reference backend, slow)."""
    ca = require("casadi", "crosscheck")

    ds = np.asarray(interval_m, dtype=float)
    n = len(b_max)
    b = ca.SX.sym("b", n)
    c = ca.SX.sym("c", n)
    time_s = ca.sum1(2.0 * ds / (c[:-1] + c[1:]))
    db = b[1:] - b[:-1]
    constraints = ca.vertcat(c * c - b, db)
    reach = 2.0 * a_lon_max_mps2 * ds
    c_max = np.sqrt(b_max)
    solver = ca.nlpsol("speed_profile", "ipopt", {"x": ca.vertcat(b, c), "f": time_s, "g": constraints},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                        "ipopt.tol": tol, "ipopt.max_iter": 3000})
    guess_c = 0.5 * np.minimum(c_max, np.sqrt(a_lon_max_mps2 * np.min(ds)))
    result = solver(x0=np.concatenate([guess_c ** 2, guess_c]),
                    lbx=np.zeros(2 * n), ubx=np.concatenate([b_max, c_max]),
                    lbg=np.concatenate([np.full(n, -np.inf), -reach]),
                    ubg=np.concatenate([np.zeros(n), reach]))
    if not solver.stats()["success"]:
        raise RuntimeError(f"IPOPT failed on the speed profile: {solver.stats()['return_status']}")
    solution = np.asarray(result["x"]).ravel()
    # IPOPT meets constraints only to its tolerance (~1e-7 relative in a_lon): keep the largest
    # exactly feasible profile below its answer. This can only lower b, so it never hides a
    # suboptimal IPOPT solution.
    return forward_backward(ds, np.minimum(b_max, np.clip(solution[n:] ** 2, 0.0, None)), a_lon_max_mps2)


def cvxpy_clarabel(interval_m: np.ndarray, b_max: np.ndarray, a_lon_max_mps2: float) -> np.ndarray:
    """The same optimum from the DCP form of the convex program (Clarabel; cross-check backend)."""
    cp = require("cvxpy", "crosscheck")

    ds = np.asarray(interval_m, dtype=float)
    n = len(b_max)
    b, c = cp.Variable(n), cp.Variable(n)
    reach = 2.0 * a_lon_max_mps2 * ds
    problem = cp.Problem(cp.Minimize(cp.sum(cp.multiply(2.0 * ds, cp.inv_pos(c[:-1] + c[1:])))),
                         [b >= 0, b <= b_max, c >= 0, cp.square(c) <= b, cp.abs(b[1:] - b[:-1]) <= reach])
    problem.solve(solver=cp.CLARABEL)
    if problem.status != cp.OPTIMAL:
        raise RuntimeError(f"Clarabel failed on the speed profile: {problem.status}")
    # As for IPOPT: keep the largest exactly feasible profile below the interior-point answer.
    return forward_backward(ds, np.minimum(b_max, np.clip(c.value, 0.0, None) ** 2), a_lon_max_mps2)


def max_speed_sq_profile(interval_m: np.ndarray, b_max: np.ndarray, a_lon_max_mps2: float,
                         backend: str = "forward_backward") -> np.ndarray:
    """Minimum-time b = v^2 (n,) for intervals (n-1,) and limits (n,); see the module docstring."""
    interval_m = np.asarray(interval_m, dtype=float)
    b_max = np.asarray(b_max, dtype=float)
    if b_max.ndim != 1 or interval_m.shape != (len(b_max) - 1,):
        raise ValueError(f"need n limits and n-1 intervals, got {b_max.shape} and {interval_m.shape}")
    if not a_lon_max_mps2 > 0.0:
        raise ValueError(f"longitudinal acceleration limit must be positive, got {a_lon_max_mps2}")
    if backend == "forward_backward":
        return forward_backward(interval_m, b_max, a_lon_max_mps2)
    if backend == "casadi":
        return casadi_ipopt(interval_m, b_max, a_lon_max_mps2)
    if backend == "cvxpy":
        return cvxpy_clarabel(interval_m, b_max, a_lon_max_mps2)
    raise ValueError(f"unknown speed-profile backend {backend!r}; known: {', '.join(BACKENDS)}")


def interval_times_s(interval_m: np.ndarray, speed_mps: np.ndarray) -> np.ndarray:
    """Duration of each interval at constant acceleration: 2 ds / (v_i + v_{i+1})."""
    return 2.0 * interval_m / (speed_mps[:-1] + speed_mps[1:])
