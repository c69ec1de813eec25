"""Front quality indicators (Case Study II): HV, GD+ and IGD+ on jointly normalised fronts.

Hypervolume comes from moocore (exact in 3-D). GD+ is not in moocore, so both "plus" distances
are computed here from one modified distance (Ishibuchi et al. 2015):

    d+(a, r) = || max(a - r, 0) ||_2                (a: approximation point, r: reference point)
    GD+(A, R)  = mean over a in A of min over r in R of d+(a, r)
    IGD+(A, R) = mean over r in R of min over a in A of d+(a, r)

The test suite checks IGD+ against ``moocore.igd_plus``.
"""
from __future__ import annotations

import moocore
import numpy as np


def normalise_jointly(fronts: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Scale every objective to [0, 1] using the min and max over the union of all fronts."""
    stacked = np.vstack([f for f in fronts.values() if len(f)])
    lo, hi = stacked.min(axis=0), stacked.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    return {k: (np.asarray(f, float) - lo) / span for k, f in fronts.items()}


def _plus_distances(approx: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Matrix d+(a_i, r_j) of shape (len(approx), len(reference))."""
    diff = np.maximum(approx[:, None, :] - reference[None, :, :], 0.0)
    return np.sqrt((diff ** 2).sum(axis=2))


def gd_plus(approx: np.ndarray, reference: np.ndarray) -> float:
    return float(_plus_distances(np.asarray(approx, float), np.asarray(reference, float)).min(axis=1).mean())


def igd_plus(approx: np.ndarray, reference: np.ndarray) -> float:
    return float(_plus_distances(np.asarray(approx, float), np.asarray(reference, float)).min(axis=0).mean())


def hypervolume(points: np.ndarray, ref=(1.0, 1.0, 1.0)) -> float:
    points = np.asarray(points, float)
    return float(moocore.hypervolume(points, ref=np.asarray(ref, float))) if len(points) else 0.0


def indicator_table(fronts: dict[str, np.ndarray], reference_key: str) -> list[dict]:
    """HV (ref 1,1,1), GD+ and IGD+ (against ``fronts[reference_key]``) after joint normalisation."""
    normed = normalise_jointly(fronts)
    ref = normed[reference_key]
    return [{"front": k, "points": len(f), "HV": hypervolume(f), "GD+": gd_plus(f, ref), "IGD+": igd_plus(f, ref)}
            for k, f in normed.items()]
