"""The geometry budget of a study: vertices, holes, no-go zones and depots of every map, checked
before any work starts (:meth:`milpdesign.model.study.Study.check_size`; the CLI's ``--force``
lifts it). The limits and why they exist are in :mod:`milpdesign.model.limits`.

These are size limits, not validity rules: a map of 5 000 vertices is a valid map whose runs take
long (the executor tests every link of a path against every edge of a blocked area), so the user
may insist.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from milpdesign.model.errors import InputError
from milpdesign.model.limits import MAX_DEPOTS, MAX_HOLES, MAX_VERTICES_PER_MAP, MAX_VERTICES_PER_POLYGON, MAX_ZONES

if TYPE_CHECKING:  # study.py imports this module
    from milpdesign.model.study import Study


def check_geometry_budget(study: Study) -> None:
    """Refuse (InputError naming the study file, the map and the field) a map beyond the budget."""
    for index, world in enumerate(study.maps.values()):
        def fail(field: str, message: str, world=world, index=index) -> None:
            raise InputError(study.path, f"map {world.name!r}: {message}, above the limit; simplify the map or pass "
                             "--force", key=f"maps[{index}]", field=field)

        polygons = [("boundary", world.boundary_xy), *((f"holes[{i}]", h) for i, h in enumerate(world.holes_xy)),
                    *((f"no_go[{i}].polygon", z.polygon_xy) for i, z in enumerate(world.no_go))]
        for field, ring in polygons:
            if len(ring) > MAX_VERTICES_PER_POLYGON:
                fail(field, f"{len(ring):,} vertices (at most {MAX_VERTICES_PER_POLYGON:,} per polygon)")
        total = sum(len(ring) for _, ring in polygons)
        if total > MAX_VERTICES_PER_MAP:
            fail("boundary", f"{total:,} vertices in all (at most {MAX_VERTICES_PER_MAP:,} per map)")
        for field, n, limit in (("holes", len(world.holes_xy), MAX_HOLES), ("no_go", len(world.no_go), MAX_ZONES),
                                ("starts", len(world.starts_xy), MAX_DEPOTS)):
            if n > limit:
                fail(field, f"{n:,} {field.replace('_', '-')} entries (at most {limit:,})")
