"""Acceptance: a synthetic vignetted field is corrected to uniform within 1 %."""
import numpy as np
import pytest

from maskgen.calibration.response import LinearResponse
from maskgen.errors import RenderError
from shapely.geometry import MultiPolygon

from maskgen.projector.designs import disk_outline, from_outline
from maskgen.projector.flatfield import flat_correction, flat_from_native, flat_from_photo
from maskgen.projector.frames import FrameOptions, render_frame
from maskgen.projector.geometry import Homography
from tests.projector.conftest import render_camera, setup, vignette


def _usable(grid, frac=0.6):
    c = grid.mirror_centres()
    pw, ph = grid.plane_size
    return (np.abs(c[..., 0] - pw / 2) < frac * pw / 2) & (np.abs(c[..., 1] - ph / 2) < frac * ph / 2)


@pytest.mark.parametrize("layout,size", [("orthogonal", (320, 240)), ("diamond", (320, 480))])
def test_vignetted_field_corrected_within_one_percent(layout, size):
    dev, grid, mm_to_px, mm_to_cam = setup(layout, *size)
    radiance, truth = vignette(grid, mm_to_px)
    photo = render_camera(radiance, mm_to_cam, noise=0.01, blur_px=1.0, seed=21, bits=16)
    flat = flat_from_photo(photo, grid, Homography(mm_to_px), mm_to_cam, smooth_px=2.0)
    usable = _usable(grid)
    corr = flat_correction(flat, grid, usable)
    true_field = truth(grid.mirror_centres())
    delivered = true_field * corr.attenuation
    residual = delivered[usable] / delivered[usable].mean() - 1
    assert np.abs(residual).max() < 0.01
    assert 0.0 < corr.usable_fraction < 1.0 and corr.photo_noise > 0
    before = true_field[usable] / true_field[usable].mean() - 1
    assert np.abs(before).max() > 0.05  # there was something to correct


def test_frames_through_the_flat_field_deliver_a_uniform_dose():
    dev, grid, mm_to_px, mm_to_cam = setup("orthogonal", 320, 240)
    radiance, truth = vignette(grid, mm_to_px)
    photo = render_camera(radiance, mm_to_cam, noise=0.01, seed=22, bits=16)
    homography = Homography(mm_to_px)
    flat = flat_from_photo(photo, grid, homography, mm_to_cam)
    sheet = disk_outline(9.0)
    for lit in (None, 0.5):  # the usable maximum, and half full scale (relative units)
        design = from_outline(sheet, MultiPolygon([sheet]), name="disk").with_lit_intensity(lit)
        frame = render_frame(design, grid, homography, LinearResponse(1.0), flat, FrameOptions(bits=8))
        # what the *true* field delivers, relative to full scale at the field centre
        field = truth(grid.mirror_centres()) / truth(np.array(grid.field_centre))
        light = frame.levels / 255.0 * field
        inner = frame.coverage == 1.0
        want = frame.usable_max_mw_cm2 if lit is None else lit
        assert np.abs(light[inner] / want - 1).max() < 0.01
        assert frame.checks["roundtrip"]["max_relative_error"] < 0.01
    log = {s["stage"]: s for s in frame.log}
    assert log["flat_field"]["usable_max_mw_cm2"] == pytest.approx(frame.usable_max_mw_cm2)
    assert frame.usable_max_mw_cm2 < 1.0


def test_native_flat_and_dark_usable_area_refused():
    dev, grid, _, _ = setup()
    image = np.ones(grid.shape)
    image[:, :40] = 0.01  # a dark band where a design would sit
    flat = flat_from_native(image, grid, smooth_px=0.0)
    ok = np.zeros(grid.shape, bool)
    ok[100:120, 100:120] = True
    assert flat_correction(flat, grid, ok).usable_fraction == pytest.approx(1.0)
    bad = np.zeros(grid.shape, bool)
    bad[100:120, 10:30] = True
    with pytest.raises(RenderError, match="move the design into the lit field"):
        flat_correction(flat, grid, bad)
    with pytest.raises(RenderError, match="not the device's"):
        flat_from_native(np.ones((10, 10)), grid)
