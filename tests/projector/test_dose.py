"""Dose physics per projector mode and the dose check (issue 8, items 1, 2 and 6).

The end-to-end tests unpack the written frames *independently* (bit positions and
exposures read from the manifest, channels decoded here, not with maskgen's unpacker)
and compare the dose each mirror receives with the disk report's I(R) x exposure.
"""
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from maskgen.calibration import LinearResponse, fit_projector, loads, read_projector_csv
from maskgen.cli.main import cli
from maskgen.errors import CalibrationError
from maskgen.projector.dose import FrameMode, dose_check, level_model

ROOT = Path(__file__).resolve().parents[2]
DEMO_CSV = ROOT / "templates" / "data" / "demo_projector.csv"
DEMO = loads((ROOT / "maskgen" / "data" / "demo_calibration.json").read_bytes())


@pytest.fixture
def run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    return lambda *args: runner.invoke(cli, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def cap(tmp_path_factory):
    """The issue's sphere cap: ``maskgen disk sphere --radius 10 --curvature-radius 12``."""
    folder = tmp_path_factory.mktemp("cap")
    res = CliRunner().invoke(cli, ["disk", "sphere", "--radius", "10", "--curvature-radius", "12",
                                   "--calibration", "demo", "--out", str(folder / "cap.png"),
                                   "--report"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return folder / "cap.png"


# -- the level model ---------------------------------------------------------------------
def test_pattern_modes_are_linear_in_on_time_with_a_video_table():
    response = DEMO.response
    lo, hi = response.intensity_range_mw_cm2
    model = level_model(response, FrameMode.PATTERNS, 8)
    assert model.linear and model.measured_in == "video"
    assert (model.black_mw_cm2, model.full_on_mw_cm2) == (lo, hi)
    f = np.linspace(0, 1, 11)
    # eq. (1): black + (full - black) * fraction, and fraction() is its exact inverse
    np.testing.assert_allclose(model.intensity(f), lo + (hi - lo) * f, rtol=1e-15)
    np.testing.assert_allclose(model.fraction(model.intensity(f)), f, atol=1e-15)
    # the video table at half level is far below half power (gamma 2.2); patterns are not
    video = level_model(response, FrameMode.VIDEO, 8)
    assert not video.linear
    assert video.intensity(np.array([0.5]))[0] < 0.3 * hi < model.intensity(np.array([0.5]))[0]


def test_a_pattern_table_is_used_as_measured_in_pattern_modes_and_refused_for_video():
    p = fit_projector(read_projector_csv(DEMO_CSV), measured_in="patterns")
    model = level_model(p, FrameMode.PATTERNS, 8)
    assert not model.linear and model.measured_in == "patterns"
    g = np.array([0.0, 64.0, 128.0, 255.0])
    np.testing.assert_allclose(model.intensity(g[1:] / 255), p.intensity(g[1:]), rtol=1e-12)
    # dithered 1-bit frames average lit mirrors: linear whatever the table
    assert level_model(p, FrameMode.PATTERNS, 1).linear
    with pytest.raises(CalibrationError, match="measured in a DMD pattern mode.*video frames"):
        level_model(p, FrameMode.VIDEO, 8, device_name="Generic 1080p projector")


def test_a_table_short_of_full_scale_cannot_give_the_full_on_intensity():
    text = "grey,intensity_mw_cm2\n" + "\n".join(f"{g},{0.05 + 100 * (g / 255) ** 2.2:.4f}"
                                                for g in range(0, 201, 20))
    from maskgen.calibration import parse_projector_csv

    p = fit_projector(parse_projector_csv(text, "short.csv"))
    with pytest.raises(CalibrationError, match="stops at grey 200 of 255"):
        level_model(p, FrameMode.PATTERNS, 8)
    assert not level_model(p, FrameMode.VIDEO, 8).linear  # video frames use it as measured


def test_no_projector_calibration_is_linear_without_black_level():
    model = level_model(LinearResponse(2.0), FrameMode.PATTERNS, 8)
    assert model.linear and model.black_mw_cm2 == 0.0 and model.measured_in == "none"
    np.testing.assert_allclose(model.intensity(np.array([0.25])), [0.5])


def test_measured_in_is_stored_and_old_files_read_as_video(tmp_path):
    from maskgen.calibration import from_json_dict, to_json_dict
    from maskgen.calibration.chain import Calibration

    p = fit_projector(read_projector_csv(DEMO_CSV), measured_in="patterns")
    d = to_json_dict(Calibration(None, p))
    assert d["projector"]["measured_in"] == "patterns"
    assert from_json_dict(d).projector.measured_in.value == "patterns"
    del d["projector"]["measured_in"]
    assert from_json_dict(d).projector.measured_in.value == "video"
    with pytest.raises(CalibrationError, match="measured_in='hdmi' must be one of video, patterns"):
        fit_projector(read_projector_csv(DEMO_CSV), measured_in="hdmi")


def test_calibrate_projector_measured_in_option(run):
    res = run("calibrate", "projector", DEMO_CSV, "--measured-in", "patterns", "--out", "cal.json")
    assert res.exit_code == 0, res.output
    assert "measured in patterns mode" in res.output
    assert json.loads(Path("cal.json").read_text())["projector"]["measured_in"] == "patterns"
    res = run("calibrate", "projector", DEMO_CSV, "--measured-in", "hdmi", "--out", "c2.json")
    assert res.exit_code == 2 and "hdmi" in res.output and "Traceback" not in res.output


# -- the dose check on synthetic patterns --------------------------------------------------
def test_dose_check_sees_a_wrong_level_and_ignores_edges():
    model = level_model(DEMO.response, FrameMode.PATTERNS, 8)
    h = w = 40
    coverage = np.zeros((h, w))
    coverage[5:35, 5:35] = 1.0
    want = 30.0
    level = np.rint(model.fraction(np.array([want]))[0] * 255)
    levels = np.where(coverage > 0, level, 0).astype(np.uint8)
    kw = dict(grey=True, coverage=coverage, target_mw_cm2=coverage * want, repetitions=3,
              requested_us=3 * 255 * 100, model=model, relative_field=1.0)
    planes = [(((levels >> k) & 1).astype(bool), 1, 100 << k) for k in range(8)]
    good = dose_check(patterns=planes, **kw)
    assert good["passed"] and good["delivered_over_design"]["p95_abs"] < 0.01
    assert good["delivered_over_design"]["mirrors"] == 26 * 26  # 2 px left out at each edge
    # the same levels as one 8-bit time-weighted pattern deliver the same dose
    same = dose_check(patterns=[(levels, 8, 255 * 100)], **kw)
    assert same["delivered_over_design"]["median"] == pytest.approx(
        good["delivered_over_design"]["median"], abs=1e-12)
    # a wrong edge ring is outside the margin; a wrong interior is caught
    bad = levels.copy()
    bad[5:7, 5:35] = 255
    assert dose_check(patterns=[(bad, 8, 25500)], **kw)["passed"]
    bad[10:30, 10:30] = level // 2
    res = dose_check(patterns=[(bad, 8, 25500)], **kw)
    assert not res["passed"] and res["delivered_over_design"]["median_abs"] > 0.3


def test_black_level_warns_when_it_contracts_dark_regions_beyond_the_noise():
    model = level_model(DEMO.response, FrameMode.PATTERNS, 8)
    coverage = np.zeros((20, 20))
    coverage[5:15, 5:15] = 1.0
    pattern = (coverage > 0, 1, 10_000_000)
    kw = dict(grey=False, coverage=coverage, target_mw_cm2=coverage * model.full_on_mw_cm2,
              patterns=[pattern], model=model, relative_field=1.0, material=DEMO.material)
    short = dose_check(repetitions=1, requested_us=10_000_000, material_exposure_s=1200.0, **kw)
    assert short["black_level"]["warning"] is None
    assert short["black_level"]["dark_dose_max_mj_cm2"] == pytest.approx(model.black_mw_cm2 * 10)
    # a material curve measured with 0.05 s exposures: 10 s of black level is 200x that
    # exposure, an equivalent 14 mW/cm2, and contracts the dark regions visibly
    long = dose_check(repetitions=1, requested_us=10_000_000, material_exposure_s=0.05, **kw)
    b = long["black_level"]
    assert b["lambda_shift"] > b["material_noise_lambda"] and "black level" in b["warning"]


# -- end to end: independent unpacking --------------------------------------------------
def _profile(report_path: Path):
    rep = json.loads(report_path.read_text())
    return np.asarray(rep["profile"]["R_mm"]), np.asarray(rep["profile"]["intensity_mw_cm2"])


def _mirror_mm(shape, manifest: dict):
    """Sample-plane mm of every mirror centre (orthogonal grid), from the manifest's homography."""
    warp = next(s for s in manifest["steps"][0]["pipeline"] if s["stage"] == "warp")
    H = np.asarray(warp["homography_mm_to_px"])
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    px = np.stack([cols + 0.5, rows + 0.5, np.ones_like(cols)], axis=-1) @ np.linalg.inv(H).T
    return px[..., 0] / px[..., 2], px[..., 1] / px[..., 2], abs(H[0, 0])


def _rel_deviation(dose, manifest, report, exposure_s, radius_mm=10.0):
    R, I = _profile(report)
    x, y, px_per_mm = _mirror_mm(dose.shape, manifest)
    r = np.hypot(x, y)
    inside = r < radius_mm - 2.5 / px_per_mm  # whole mirrors, 2 px from the rim
    want = np.interp(r[inside], R, I) * exposure_s
    cal = DEMO.response
    ok = want > cal.intensity_range_mw_cm2[0] * exposure_s * 1.01  # reachable above the black level
    return dose[inside][ok] / want[ok] - 1.0


def test_bitplane_sphere_cap_delivers_the_sidecar_dose(run, cap):
    """The issue's case: lcr6500 bit-planes, 1200 s; median <= 2 %, p95 <= 5 %."""
    res = run("frames", cap, "--device", "lcr6500", "--exposure", 1200, "--out", "f")
    assert res.exit_code == 0, res.output
    manifest = json.loads(Path("f/manifest.json").read_text())
    rgb = np.asarray(Image.open("f/frame_0000.png").convert("RGB")).astype(np.int64)
    on_us = np.zeros(rgb.shape[:2])
    block = manifest["schedule"][0]
    channel_of = {"G": 1, "R": 0, "B": 2}
    for p in block["patterns"]:
        name = p["channel"]                      # e.g. "G3": channel letter, bit in it
        plane = (rgb[..., channel_of[name[0]]] >> int(name[1:])) & 1
        assert p["bit_position"] == "GRB".index(name[0]) * 8 + int(name[1:])
        on_us += plane * p["exposure_us"]
    on_us *= block["repetitions"]
    total_us = block["repetitions"] * sum(p["exposure_us"] for p in block["patterns"])
    lo, hi = DEMO.response.intensity_range_mw_cm2
    dose = (hi * on_us + lo * (total_us - on_us)) * 1e-6     # mJ/cm^2, linear in on-time
    dev = _rel_deviation(dose, manifest, cap.with_suffix(".json"), 1200.0)
    assert dev.size > 500_000
    assert np.median(np.abs(dev)) <= 0.02 and np.percentile(np.abs(dev), 95) <= 0.05
    check = manifest["steps"][0]["checks"]["dose"]
    assert check["passed"] and check["frame_mode"] == "patterns"
    assert check["delivered_over_design"]["median_abs"] == pytest.approx(np.median(np.abs(dev)), abs=2e-3)
    stage = next(s for s in manifest["steps"][0]["pipeline"] if s["stage"] == "response")
    assert stage["frame_mode"] == "patterns" and stage["measured_in"] == "video"
    assert "dose check (patterns)" in res.output


def test_video_frames_go_through_the_measured_gamma(run, cap):
    res = run("frames", cap, "--device", "generic-1080p", "--exposure", 1200, "--out", "v")
    assert res.exit_code == 0, res.output
    manifest = json.loads(Path("v/manifest.json").read_text())
    grey = np.asarray(Image.open("v/frame_0000.png")).astype(float)
    cal = DEMO.response
    lo_g, hi_g = cal.grey_range(8)
    intensity = np.where(grey > 0, cal.intensity(np.clip(grey, lo_g, hi_g), 8), cal.intensity_range_mw_cm2[0])
    dev = _rel_deviation(intensity * 1200.0, manifest, cap.with_suffix(".json"), 1200.0)
    assert np.median(np.abs(dev)) <= 0.02 and np.percentile(np.abs(dev), 95) <= 0.05
    assert manifest["steps"][0]["checks"]["dose"]["frame_mode"] == "video"


def test_pattern_table_for_a_video_projector_is_one_line_exit_2(run, cap):
    assert run("calibrate", "projector", DEMO_CSV, "--measured-in", "patterns",
               "--out", "p.json").exit_code == 0
    res = run("frames", cap, "--device", "generic-1080p", "--calibration", "p.json",
              "--exposure", 1200, "--out", "x")
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert res.output.count("\n") == 1 and "--measured-in video" in res.output
    assert not Path("x").exists()


def test_a_coarse_grey_step_fails_the_dose_check_unless_allowed(run, cap):
    res = run("frames", cap, "--device", "lcr6500", "--bits", 5, "--exposure", 1200, "--out", "b")
    assert res.exit_code == 1 and "misses the design" in res.output and "nothing written" in res.output
    assert not Path("b").exists()
    res = run("frames", cap, "--device", "lcr6500", "--bits", 5, "--exposure", 1200, "--out", "b",
              "--allow-dose-error")
    assert res.exit_code == 0 and "written anyway" in res.output
    check = json.loads(Path("b/manifest.json").read_text())["steps"][0]["checks"]["dose"]
    assert not check["passed"] and check["delivered_over_design"]["p95_abs"] > 0.05


def test_edge_margin_erosion_matches_scipy():
    """The margin (cv2.erode) equals binary erosion by the same rectangle, borders outside."""
    from scipy.ndimage import binary_erosion

    from maskgen.projector.dose import _erode

    mask = np.random.default_rng(1).random((120, 90)) > 0.03
    for rows, cols in ((2, 2), (4, 2), (10, 3)):
        want = binary_erosion(mask, structure=np.ones((2 * rows + 1, 2 * cols + 1), bool), border_value=0)
        assert np.array_equal(_erode(mask, rows, cols), want)
