"""Frames: lit area within 1 %, design -> frame -> inverse warp within the stated tolerance."""
import numpy as np
import pytest

from maskgen.calibration.response import LinearResponse
from maskgen.cli.disk import load_calibration
from maskgen.errors import RenderError
from maskgen.patterns import array, cone
from maskgen.projector.designs import from_layout, from_radial_profile
from maskgen.projector.frames import FrameOptions, Quantiser, render_frame
from maskgen.projector.geometry import Homography
from tests.projector.conftest import perspective, small_device

DEMO = load_calibration("demo")[0]


def _rig(layout):
    dev = small_device(320, 480 if layout == "diamond" else 240, layout)
    pw, ph = dev.grid.plane_size
    return dev.grid, Homography(perspective(9.0, 7.0, (pw / 2, ph / 2), tilt=(5e-4, -4e-4)))


@pytest.mark.parametrize("layout", ["orthogonal", "diamond"])
@pytest.mark.parametrize("design", [cone(lam_par=0.9, size=18.0), array(lam_par=0.8, size=18.0, nx=3, ny=3)])
def test_on_off_lit_area_within_one_percent(layout, design):
    grid, h = _rig(layout)
    frame = render_frame(from_layout(design).placed((0.7, -0.4), 12.0), grid, h, DEMO.response,
                         None, FrameOptions(bits=8))
    area = frame.checks["lit_area"]
    assert area["coverage_mm2"] == pytest.approx(design.lit.area, rel=1e-4)  # exact coverage
    assert abs(area["relative_error"]) < 0.01
    rt = frame.checks["roundtrip"]
    assert rt["points"] > 1000 and rt["max_relative_error"] < 0.01


@pytest.mark.parametrize("layout", ["orthogonal", "diamond"])
def test_grey_roundtrip_within_one_percent(layout):
    """Stated tolerance: 8-bit, gamma-2.2 response: |dI| <= 1 % of the usable maximum."""
    grid, h = _rig(layout)
    R = np.linspace(0.0, 9.0, 301)
    intensity = 20.0 + 90.0 * np.sin(R / 9.0 * 2.5) ** 2
    design = from_radial_profile(R, intensity, radius=9.0, hole=1.5).placed((0.5, 0.3))
    frame = render_frame(design, grid, h, DEMO.response, None, FrameOptions(bits=8))
    rt = frame.checks["roundtrip"]
    assert rt["points"] > 5000 and rt["max_relative_error"] < 0.01
    assert abs(frame.checks["power"]["relative_error"]) < 0.01
    stages = [s["stage"] for s in frame.log]
    assert stages == ["warp", "flat_field", "response", "quantise"]


def test_linear_warp_not_gamma():
    """A half-covered edge mirror gets half the intensity, not half the grey level."""
    grid, h = _rig("orthogonal")
    design = from_radial_profile(np.array([0.0, 9.0]), np.array([100.0, 100.0]), radius=9.0)
    frame = render_frame(design, grid, h, DEMO.response, None, FrameOptions(bits=8))
    edge = (frame.coverage > 0.45) & (frame.coverage < 0.55)
    assert edge.any()
    ratio = frame.delivered_mw_cm2[edge] / (100.0 * frame.coverage[edge])
    assert np.abs(ratio - 1).max() < 0.03


@pytest.mark.parametrize("dither", [Quantiser.ORDERED, Quantiser.DIFFUSION])
def test_dithered_binary_frames_keep_the_mean(dither):
    grid, h = _rig("orthogonal")
    R = np.linspace(0.0, 9.0, 101)
    design = from_radial_profile(R, 0.2 + 0.6 * R / 9.0, radius=9.0)
    frame = render_frame(design, grid, h, LinearResponse(1.0), None, FrameOptions(bits=1, dither=dither))
    assert set(np.unique(frame.levels)) <= {0, 1}
    assert abs(frame.checks["power"]["relative_error"]) < 0.01
    assert frame.checks["roundtrip"]["max_relative_error"] < 0.1  # low-passed, 2 px sigma


def test_design_larger_than_the_field_refused():
    grid, h = _rig("orthogonal")
    with pytest.raises(RenderError, match="leaves the .* projector field by"):
        render_frame(from_layout(cone(lam_par=0.9, size=40.0)), grid, h, DEMO.response)


def test_intensity_beyond_usable_maximum_refused():
    grid, h = _rig("orthogonal")
    design = from_layout(cone(lam_par=0.9, size=10.0), lit_mw_cm2=500.0)
    with pytest.raises(RenderError, match="usable maximum is 129.85"):
        render_frame(design, grid, h, DEMO.response)


def test_options_validated():
    with pytest.raises(RenderError, match="bits=9"):
        FrameOptions(bits=9)
    with pytest.raises(RenderError, match="1-bit frames"):
        FrameOptions(bits=8, dither="diffusion")
    with pytest.raises(RenderError, match="dither='fancy'"):
        FrameOptions(dither="fancy")
