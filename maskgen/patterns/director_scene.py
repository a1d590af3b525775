"""Layouts on a patterned director at the relaxer's resolution.

A mask polygonises its curved interfaces finely (chords of 2 % of the radius, so the
checker sees them compatible to ~0.003 deg).  A mesh that conforms to every chord
would refine to that scale and relax slowly; the relaxer needs the curves only to its
element size.  :func:`scene_layout` rebuilds such a layout with chords of about half
an element (never coarser than 10 % of the radius, where a chord's midpoint angle is
off by ~0.08 deg) and its rim at about half an element, the same tips and
predictions; any other layout is returned as is.
"""
from __future__ import annotations

import dataclasses
import math

from maskgen.layout import Layout

#: Coarsest chord (fraction of the local radius) a relaxation layout uses.
MAX_CHORD = 0.1


def scene_layout(layout: Layout, element_size: float) -> Layout:
    """``layout`` with its curved interfaces re-chorded for meshes of ``element_size`` mm."""
    if layout.director is None or "chord" not in layout.params:
        return layout
    if layout.name == "spiral":
        from maskgen.patterns.spiral import spiral

        p = layout.params
        radius = float(p["radius_mm"])
        chord = min(MAX_CHORD, max(float(p["chord"]), 0.5 * element_size / radius))
        # rim vertices about half an element apart (the rim is the sheet's free edge)
        rim = min(int(p["rim_vertices"]), max(32, math.ceil(4 * math.pi * radius / element_size)))
        if chord == p["chord"] and rim == p["rim_vertices"]:
            return layout
        coarse = spiral(lam_par=p["lambda_par"], nu=p["nu"], arms=p["arms"],
                        lit_fraction=p["lit_fraction"], radius=radius, core=p["core_mm"],
                        edges=p["edges"], chord=chord, rim_vertices=rim)
        return dataclasses.replace(coarse, params=layout.params, predictions=layout.predictions)
    return layout


def with_director(source, field) -> Layout:
    """``source`` (a Layout) lit on the director ``field`` instead of its own.

    The layout's tips were found for the director it was designed on; on another
    field its interfaces are in general not compatible and those predictions do not
    hold, so they are dropped, a note says so, and the layout is renamed
    ``<pattern>-<kind>`` (the relaxer then starts from the flat sheet, not from the
    pattern's registered isometry).  (A grey-scale disk design has its
    azimuthal director built in: refused.)
    """
    from maskgen.errors import MaskgenError

    if not isinstance(source, Layout):
        raise MaskgenError("director= applies to on/off patterns; a grey-scale disk design's "
                           "director is azimuthal by construction")
    if field.kind == "uniform" and field.angle_deg == 0 and source.director is None:
        return source
    same = source.director is not None and source.director.describe() == field.describe()
    if same:
        return source
    note = (f"lit on the director {field.spec()} (not the one it was designed on): its tips' "
            "predictions are dropped",)
    # a new name: the pattern's registered isometry (a pyramid for a monodomain cone)
    # is no isometry of this metric, so the scene must not seed or measure with it
    return dataclasses.replace(source, name=f"{source.name}-{field.kind}", director=field, tips=(),
                               notes=tuple(source.notes) + note, compatible=False)
