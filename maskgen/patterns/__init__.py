"""Pattern library: pure functions returning a :class:`maskgen.layout.Layout`.

Every lit/dark interface is snapped to the compatible angle of the material the
pattern is built for (docs/physics.md §2-3); the director is along x.
"""
# importing a pattern module registers it (maskgen.patterns.registry); this order is
# the order commands, help texts and messages list them in
from maskgen.patterns.cone import anticone, array, cone  # noqa: I001
from maskgen.patterns.bistrip import bistrip
from maskgen.patterns.snap import snap, snap_polyline
from maskgen.patterns.spiral import spiral

__all__ = ["anticone", "array", "bistrip", "cone", "snap", "snap_polyline", "spiral"]
