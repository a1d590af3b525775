"""Frames computed on the design's window of mirrors equal straightforward whole-grid routes."""
import dataclasses

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from maskgen.calibration.response import LinearResponse
from maskgen.errors import RenderError
from maskgen.layout import Layout
from maskgen.material import Material
from maskgen.patterns import cone
from maskgen.projector.designs import from_layout, from_radial_profile
from maskgen.projector.flatfield import flat_from_native
from maskgen.projector.frames import (FrameOptions, Quantiser, finish, in_window, render_frame,
                                      warp)
from maskgen.projector.geometry import Homography
from maskgen.projector.pixels import ProjectorGrid
from tests.projector.conftest import perspective

SHAPES = {"orthogonal": (96, 72), "diamond": (96, 144)}  # width, height px


def _rig(layout):
    grid = ProjectorGrid(*SHAPES[layout], layout)
    pw, ph = grid.plane_size
    return grid, Homography(perspective(2.0, 11.0, (pw / 2 + 3.3, ph / 2 - 1.7), tilt=(4e-3, -3e-3)))


def _holed_design():
    """An on/off design with a hole, off-centre, well inside the field."""
    sheet = Polygon([(-6, -4), (5, -5), (6, 4), (-5, 5)])
    lit = sheet.difference(shapely.Point(0.8, 0.3).buffer(1.7, 16))
    return from_layout(Layout("holed", sheet, lit, Material(0.9, 0.5)))


def _mirror_polygon(grid, r, c):
    """Mirror (r, c)'s footprint in the plane, from the documented centres (not the lattice)."""
    if grid.diamond:
        x, y = c + 0.5 + 0.5 * (r % 2), 0.5 * r + 0.5
        return Polygon([(x - 0.5, y), (x, y - 0.5), (x + 0.5, y), (x, y + 0.5)])
    return shapely.box(c, r, c + 1, r + 1)


@pytest.mark.parametrize("layout", ["orthogonal", "diamond"])
def test_window_coverage_is_each_mirrors_exact_overlap(layout):
    """Coverage on the window, embedded = area(mirror footprint & polygon) / mirror area."""
    grid, h = _rig(layout)
    design = _holed_design()
    warped = warp(design, grid, h)
    assert not warped.window.is_whole
    coverage = warped.window.embed(warped.coverage)
    rings = [Polygon(h.to_px(np.asarray(p.exterior.coords)), [h.to_px(np.asarray(i.coords))
                                                             for i in p.interiors])
             for p in design.lit.geoms]
    lit_px = shapely.union_all(rings)
    win = warped.window
    want = np.zeros(grid.shape)
    for r in range(win.row0, win.row1):
        for c in range(win.col0, win.col1):
            want[r, c] = _mirror_polygon(grid, r, c).intersection(lit_px).area / grid.mirror_area
    assert np.abs(coverage - want).max() < 1e-9
    x0, y0, x1, y1 = lit_px.bounds  # the window holds every mirror the polygon touches
    inner = grid.window((x0, y0, x1, y1), margin_px=1.0)
    assert (win.row0 <= inner.row0 and inner.row1 <= win.row1 and win.col0 <= inner.col0
            and inner.col1 <= win.col1)


@pytest.mark.parametrize("layout", ["orthogonal", "diamond"])
@pytest.mark.parametrize("k", [1, 3])
def test_window_grey_means_match_points_around_mirror_centres(layout, k):
    """Mean of the design at k x k points per mirror, built from the mirror centres."""
    grid, h = _rig(layout)
    R = np.linspace(0.0, 5.0, 51)
    design = from_radial_profile(R, 10.0 + 3.0 * R ** 2, radius=5.0).placed((0.4, -0.3), 20.0)
    warped = warp(design, grid, h, supersample=k)
    mean = warped.window.embed(warped.mean_mw_cm2)
    rows, cols = np.nonzero(warped.window.embed(warped.coverage) > 0)
    offs = (np.arange(k) + 0.5) / k - 0.5  # sub-square centres about the mirror centre
    da, db = (a.ravel() for a in np.meshgrid(offs, offs))
    centres = grid.mirror_centres()[rows, cols]  # (M, 2)
    if grid.diamond:  # a diamond's sides run along (1, 1) / 2 and (1, -1) / 2
        d = np.stack([(da + db) / 2, (da - db) / 2], axis=-1)
    else:
        d = np.stack([da, db], axis=-1)
    want = design.intensity_mw_cm2(h.to_mm(centres[:, None, :] + d[None])).mean(axis=-1)
    assert rows.size > 100
    assert np.abs(mean[rows, cols] - want).max() <= 1e-12 * want.max()
    assert np.count_nonzero(mean) == rows.size


def _whole_grid_frame(design, grid, h, response, flat, options):
    """The frame with every stage run on the whole grid (no window)."""
    warped = warp(design, grid, h, options.supersample)
    whole = warped.widened(grid.whole())
    return finish(whole, grid, h, response, flat, options)


@pytest.mark.parametrize("layout", ["orthogonal", "diamond"])
@pytest.mark.parametrize("options", [FrameOptions(bits=8), FrameOptions(bits=3, dither="ordered"),
                                     FrameOptions(bits=1, dither="diffusion")])
def test_frame_on_the_window_equals_the_whole_grid(layout, options):
    grid, h = _rig(layout)
    R = np.linspace(0.0, 5.0, 51)
    design = from_radial_profile(R, 0.2 + 0.6 * R / 5.0, radius=5.0).placed((0.5, 0.2))
    field = 1.0 - 0.2 * np.linspace(0, 1, grid.width_px)[None, :] * np.ones(grid.shape)
    flat = flat_from_native(field, grid, smooth_px=1.0)
    response = LinearResponse(1.0)
    got = render_frame(design, grid, h, response, flat, options)
    want = _whole_grid_frame(design, grid, h, response, flat, options)
    assert np.array_equal(got.levels, want.levels) and got.levels.any()
    for name in ("coverage", "target_mw_cm2", "delivered_mw_cm2"):
        assert np.allclose(getattr(got, name), getattr(want, name), rtol=0, atol=1e-13)
    assert got.checks["power"]["relative_error"] == pytest.approx(
        want.checks["power"]["relative_error"], abs=1e-12)
    # the round trip samples through cv2.remap's 1/32 px fixed point: equal to its resolution
    assert got.checks["roundtrip"]["max_error_mw_cm2"] == pytest.approx(
        want.checks["roundtrip"]["max_error_mw_cm2"], rel=1e-4)
    assert got.log[1]["usable_fraction_of_full_scale"] == want.log[1]["usable_fraction_of_full_scale"]


def test_a_frame_not_dark_around_the_window_is_rendered_on_the_whole_grid():
    grid, h = _rig("orthogonal")
    design = from_layout(cone(lam_par=0.9, size=8.0))
    warped = warp(design, grid, h)
    calls = []

    def glowing(w, g, hh, f):  # dark mirrors lit by a gradient: not uniform on the rim
        calls.append(g.shape)
        frame = finish(w, g, hh, LinearResponse(1.0), f, FrameOptions())
        ramp = np.arange(g.width_px)[None, :] * np.ones(g.shape)
        return dataclasses.replace(frame, delivered_mw_cm2=frame.delivered_mw_cm2 + ramp)

    frame = in_window(warped, grid, h, None, FrameOptions(), glowing)
    assert calls == [warped.window.shape, grid.shape]
    assert frame.delivered_mw_cm2.shape == grid.shape
    assert frame.delivered_mw_cm2[0, -1] >= grid.width_px - 1


def test_flat_field_refusal_names_the_full_grid_mirror():
    grid, h = _rig("orthogonal")
    design = from_layout(cone(lam_par=0.9, size=8.0))
    centre = np.round(h.to_px(np.zeros(2))).astype(int)
    field = np.ones(grid.shape)
    field[centre[1], centre[0]] = 0.01
    flat = flat_from_native(field, grid, smooth_px=0.0)
    with pytest.raises(RenderError, match=rf"mirror \(row {centre[1]}, col {centre[0]}\)"):
        render_frame(design, grid, h, LinearResponse(1.0), flat)


def test_progress_reports_stages_and_can_abort():
    grid, h = _rig("diamond")
    R = np.linspace(0.0, 5.0, 51)
    design = from_radial_profile(R, 0.2 + 0.6 * R / 5.0, radius=5.0)
    calls = []
    render_frame(design, grid, h, LinearResponse(1.0), progress=lambda *a: calls.append(a))
    means = [c for c in calls if c[0] == "grey means"]
    assert means and means[-1][1] == means[-1][2] > 0
    assert [c for c in calls if c[0] != "grey means"] == [("levels and checks", 0, 1),
                                                          ("levels and checks", 1, 1)]

    def stop(stage, done, total):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        render_frame(design, grid, h, LinearResponse(1.0), progress=stop)


def test_grid_window_round_trip_and_rim():
    grid = ProjectorGrid(40, 30, "diamond")
    win = grid.window((10.2, 4.1, 20.7, 9.9), margin_px=2.0)
    assert win.row0 % 8 == 0 and win.col0 % 8 == 0
    values = np.arange(win.shape[0] * win.shape[1], dtype=float).reshape(win.shape)
    full = win.embed(values)
    assert full.shape == grid.shape and np.array_equal(win.crop(full), values)
    assert win.rim_value(values) is None
    assert win.rim_value(np.zeros(win.shape)) == 0
    with pytest.raises(RenderError, match="even row"):
        type(win)(grid, 1, 5, 0, 5)
