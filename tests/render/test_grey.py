"""Grey-scale disk maps: chain accuracy, quantisation bounds, dithering, file metadata."""
import io
import json

import numpy as np
import pytest
from PIL import Image

from maskgen import disk
from maskgen.calibration import loads
from maskgen.errors import RenderError
from maskgen.render.grey import Dither, GreyOptions, grey_png_bytes, render_disk


@pytest.fixture(scope="module")
def calibration():
    from importlib import resources

    return loads(resources.files("maskgen").joinpath("data/demo_calibration.json").read_bytes())


@pytest.fixture(scope="module")
def sphere():
    return disk.design(disk.SphereCap(curvature_radius=7.0), 8.0, lam_min=0.48)


def test_pixels_deliver_the_design_within_the_reported_quantisation(calibration, sphere):
    for bits in (8, 16):
        m = render_disk(sphere.lambda_at, sphere.radius, sphere.hole, calibration,
                        GreyOptions(dpi=300, bits=bits))
        px = m.pixels
        assert px.dtype == (np.uint8 if bits == 8 else np.uint16)
        # read lambda back from each pixel and compare with the design at that radius
        n = px.shape[0]
        c = (np.arange(n) + 0.5) * m.pixel_mm - n * m.pixel_mm / 2
        rr = np.hypot(c[None, :], c[::-1, None])
        inside = rr <= sphere.radius
        back = np.asarray(calibration.grey_to_lambda(px[inside], bits), float)
        err = np.abs(back - sphere.lambda_at(rr[inside]))
        assert err.max() <= m.quantisation_error + m.interpolation_error + 1e-12
        assert np.all(px[~inside] == 0)
    assert m.quantisation_error < 1e-4  # 16 bit


def test_radial_samples_knob_trades_interpolation_error(calibration, sphere):
    errs = [render_disk(sphere.lambda_at, sphere.radius, 0.0, calibration,
                        GreyOptions(dpi=50, radial_samples=n)).interpolation_error for n in (65, 257, 1025)]
    assert errs[0] > errs[1] > errs[2]
    rate = np.polyfit(np.log([65, 257, 1025]), np.log(errs), 1)[0]
    assert -2.3 < rate < -1.7  # linear interpolation: second order


@pytest.mark.parametrize("dither", [Dither.ORDERED, Dither.DIFFUSION])
def test_dithered_lit_fraction_follows_intensity(calibration, sphere, dither):
    m = render_disk(sphere.lambda_at, sphere.radius, 0.0, calibration, GreyOptions(dpi=600, dither=dither))
    assert m.pixels.dtype == bool
    assert abs(m.lit_fraction_error) < 5e-3


def test_png_records_dpi_bits_and_provenance(calibration, sphere):
    opts = GreyOptions(dpi=254, bits=16)
    m = render_disk(sphere.lambda_at, sphere.radius, 0.0, calibration, opts)
    img = Image.open(io.BytesIO(grey_png_bytes(m, opts, {"target": "sphere"})))
    assert img.mode == "I;16"
    assert img.info["dpi"][0] == pytest.approx(254, abs=0.05)
    meta = json.loads(img.info["maskgen"])
    assert meta["target"] == "sphere" and meta["raster"]["bits"] == 16
    # true size: the disk spans 2 R / pixel size pixels
    assert np.asarray(img).shape[0] == pytest.approx(2 * (8 + 1.0) / opts.pixel_mm, abs=1)


@pytest.mark.parametrize("kw,match", [({"bits": 12}, "bits"), ({"dpi": 0}, "dpi"),
                                      ({"radial_samples": 3}, "radial_samples"), ({"margin_mm": -1}, "margin")])
def test_bad_options(kw, match):
    with pytest.raises(RenderError, match=match):
        GreyOptions(**kw)
