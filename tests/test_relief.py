"""--min-feature: point contacts split along +-theta, acute corners filleted, Omega kept."""
from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import MultiPolygon

from maskgen.check import check_layout
from maskgen.errors import PatternError
from maskgen.layout import as_multipolygon
from maskgen.patterns import anticone, array, bistrip, cone
from maskgen.relief import relieve
from maskgen.render import RenderOptions, provenance, read_layout, render_bytes
from maskgen.render.report import report_dict
from tests.render.conftest import assert_same_geometry

D_UM = 10.0
D = D_UM * 1e-3


def regions(layout, tone):
    """(chrome, clear-inside-the-sheet) polygons of a layout for a tone."""
    lit, dark = layout.lit, as_multipolygon(layout.sheet.difference(layout.lit))
    return (dark, lit) if tone == "lit-clear" else (lit, dark)


def acute_convex(region: MultiPolygon, sheet, interior_only: bool) -> list[tuple]:
    """Vertices of ``region`` with an interior angle below 90 deg (what DRC flags)."""
    out = []
    for poly in region.geoms:
        poly = shapely.orient_polygons(poly)
        for ring in (poly.exterior, *poly.interiors):
            pts = np.asarray(ring.coords)[:-1]
            e1, e2 = pts - np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0) - pts
            cross = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
            angle = math.pi - np.arctan2(cross, (e1 * e2).sum(axis=1))
            for p in pts[(cross > 0) & (angle < math.pi / 2 - 1e-6)]:
                if interior_only and sheet.boundary.distance(shapely.Point(p)) < 1e-9:
                    continue
                out.append(tuple(p))
    return out


def min_gap(region: MultiPolygon) -> float:
    """Smallest distance between two polygons of a region (inf for one polygon)."""
    polys = list(region.geoms)
    return min((a.distance(b) for a, b in itertools.combinations(polys, 2)), default=math.inf)


def drc_clean(layout, tone):
    chrome, clear = regions(layout, tone)
    assert not acute_convex(chrome, layout.sheet, interior_only=False)
    assert not acute_convex(clear, layout.sheet, interior_only=True)
    assert min_gap(chrome) >= D * (1 - 1e-9)
    assert min_gap(clear) >= D * (1 - 1e-9)


@pytest.mark.parametrize("build", [lambda: cone(lam_par=0.8), lambda: anticone(lam_par=0.8),
                                   lambda: cone(lam_par=0.5), lambda: anticone(lam_par=0.5)],
                         ids=["cone", "anticone", "cone-theta<45", "anticone-theta<45"])
def test_single_tip_splits_compatibly_into_two_halves_of_omega(build):
    layout = build()
    chrome, _ = regions(layout, "lit-clear")
    assert min_gap(chrome) == 0 or min_gap(regions(layout, "lit-opaque")[0]) == 0  # a contact
    relief = relieve(layout, D_UM)
    out = relief.layout
    (tip,) = layout.tips
    halves = [t for t in out.tips if math.hypot(t.x_mm - tip.x_mm, t.y_mm - tip.y_mm) <= D]
    assert len(halves) == 2 and relief.contacts_split == 1
    assert len(out.tips) == 2 + len(relief.corners)  # and one per fillet on the sheet edge
    np.testing.assert_allclose([t.angle_rad for t in halves], [tip.angle_rad / 2] * 2, rtol=1e-12)
    gap = math.hypot(halves[0].x_mm - halves[1].x_mm, halves[0].y_mm - halves[1].y_mm)
    assert gap == pytest.approx(D, rel=1e-12)
    assert relief.tips[0].change_rad == pytest.approx(0.0, abs=1e-12)
    if not relief.corners:
        assert check_layout(out).success and check_layout(out).ignored_short == 0  # all at +-theta
    assert out.params["min_feature_um"] == D_UM and "min feature" in out.notes[-1]


@pytest.mark.parametrize("tone", ["lit-clear", "lit-opaque"])
@pytest.mark.parametrize("build", [
    lambda: cone(lam_par=0.8), lambda: anticone(lam_par=0.8),
    lambda: array(lam_par=0.8, nx=3, ny=2),                       # rays leave through the sides
    lambda: array(lam_par=0.8, width=40, height=10, nx=2, ny=3),  # through top and bottom
    lambda: array(lam_par=0.5, nx=2, ny=2), lambda: bistrip(lam_par=0.8),
    lambda: bistrip(lam_par=0.5)], ids=["cone", "anticone", "array-sides", "array-top",
                                        "array-theta<45", "bistrip", "bistrip-acute-teeth"])
def test_relieved_layouts_pass_a_width_and_space_check_and_keep_every_omega(build, tone):
    layout = build()
    relief = relieve(layout, D_UM, tone=tone)
    drc_clean(relief.layout, tone)
    assert relief.gaps_left == ()
    for change in relief.tips:  # interior tips: the relief inside a loop keeps its Omega
        assert abs(change.change_rad) < 1e-9, change
        assert change.after >= 1
    assert abs(relief.lit_area_change_mm2) < 10 * D * layout.size_mm
    for corner in relief.corners:
        assert corner.angle_deg < 90 and corner.radius_mm == pytest.approx(D / 2)


def test_fillets_on_the_sheet_edge_report_the_curvature_they_bring_in():
    relief = relieve(cone(lam_par=0.8), D_UM, tone="lit-opaque")  # lit (chrome) meets the edge at theta
    assert len(relief.corners) == 4
    assert {round(c.angle_deg, 4) for c in relief.corners} == {round(cone(lam_par=0.8).material.theta_deg, 4)}
    assert all(c.omega_rad < 0 for c in relief.corners)  # the edge's turning, moved inside
    assert relief.introduced_rad == pytest.approx(relief.corners[0].omega_rad)
    assert 0 < relief.incompatible_length_mm < 4 * math.pi * D  # only the four arcs
    assert relieve(cone(lam_par=0.8), D_UM).corners == ()  # lit-clear: nothing to fillet


def test_a_20x20_array_splits_every_cell():
    layout = array(lam_par=0.8, size=200.0, nx=20, ny=20)
    relief = relieve(layout, D_UM)
    assert relief.contacts_split == 400 and not relief.corners
    assert len(relief.layout.tips) == len(layout.tips) + 400
    assert max(abs(t.change_rad) for t in relief.tips) < 1e-9
    assert check_layout(relief.layout).success


def test_bad_min_feature():
    with pytest.raises(PatternError, match=r"min_feature=0 um must be in \(0, 1000\] um"):
        relieve(cone(), 0)
    with pytest.raises(PatternError, match="min_feature=nan"):
        relieve(cone(), float("nan"))
    with pytest.raises(PatternError, match="too large for these cells"):
        relieve(array(lam_par=0.8, size=2.0, nx=20, ny=20), 100)


@pytest.mark.parametrize("ext", [".svg", ".dxf", ".gds"])
def test_every_mask_format_draws_the_relieved_geometry(tmp_path, ext):
    layout = array(lam_par=0.8, nx=2, ny=2, size=20.0)
    options = RenderOptions(min_feature_um=D_UM, tone="lit-opaque", label=False)
    relief = relieve(layout, D_UM, tone="lit-opaque")
    path = tmp_path / f"mask{ext}"
    prov = provenance(layout, command="test")
    path.write_bytes(render_bytes(layout, ext[1:], options, prov))
    sheet, lit, meta = read_layout(path)
    assert_same_geometry(lit, relief.layout.lit, tol=1e-5)
    assert meta["render_options"]["min_feature_um"] == D_UM
    report = json.loads(json.dumps(report_dict(layout, outputs=[str(path)], options=options,
                                               provenance=prov)))
    assert report["relief"]["contacts_split"] == 4
    assert len(report["relief"]["tips"]) == len(layout.tips)
    assert len(report["tips"]) == len(relief.layout.tips)


def test_contacts_it_cannot_split_are_found_and_said():
    from shapely.geometry import box

    from maskgen.layout import Layout, find_tips
    from maskgen.material import Material

    material, sheet = Material(0.8, 0.5), box(-5, -5, 15, 15)
    lit = MultiPolygon([box(0, 0, 5, 5), box(5, 5, 10, 10)])  # corner to corner at (5, 5)
    layout = Layout("drawn", sheet, lit, material, tips=find_tips(lit, sheet, material))
    relief = relieve(layout, D_UM)
    assert relief.contacts_split == 0
    assert relief.gaps_left == ((5.0, 5.0, 0.0),)
    assert "1 gap(s) under the minimum left (at 5, 5 mm)" in relief.summary()
