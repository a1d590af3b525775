"""The geometry a mask is drawn from: the layout, relieved when a minimum feature is set.

Every mask writer (and the mask report) calls :func:`mask_layout`, so one rendering
with ``min_feature_um`` draws the same relieved geometry in every format.  The relief
of the last layout is kept, so the four formats of one command relieve it once.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from maskgen.layout import Layout
from maskgen.render.options import RenderOptions

if TYPE_CHECKING:
    from maskgen.relief import Relief

_last: list = []  # [(layout, min_feature_um, tone, relief)]: one entry


def mask_layout(layout: Layout, options: RenderOptions) -> tuple[Layout, "Relief | None"]:
    """``(layout to draw, relief or None)`` for ``options.min_feature_um``."""
    if options.min_feature_um is None:
        return layout, None
    key = (options.min_feature_um, options.tone.value)
    if _last and _last[0][0] is layout and _last[0][1:3] == key:
        relief = _last[0][3]
    else:
        from maskgen.relief import relieve

        relief = relieve(layout, options.min_feature_um, tone=options.tone.value)
        _last[:] = [(layout, *key, relief)]
    return relief.layout, relief
