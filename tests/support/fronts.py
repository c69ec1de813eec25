"""Hand-made front points for the decision and report tests."""
from __future__ import annotations

from milpdesign.model.front import FrontPoint, TypeDesign


def pt(cost, energy, time, planner="AGD", **fleet) -> FrontPoint:
    """A front point; ``fleet`` as aerial_m=(count, variant)."""
    types = {t: TypeDesign(0) for t in ("aerial_m", "aerial_l", "ground")}
    for t, (n, v) in fleet.items():
        types[t] = TypeDesign(n, v, "LiPo", 10.0)
    return FrontPoint(cost, energy, time, planner, types)
