import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import maskgen.cli.frames as frames_cli
from maskgen.projector.bitplanes import unpack_bits
from tests.cli.test_projector_cli import write_profile
from tests.projector.conftest import (projected_radiance, render_camera, setup, target_radiance,
                                      vignette)

ROOT = Path(__file__).resolve().parents[2]
CONE = ROOT / "templates" / "cone.toml"


def check_manifest(folder: Path) -> dict:
    """Every frame the manifest lists exists with its checksum; every pattern names one."""
    body = json.loads((folder / "manifest.json").read_text())
    sums = {}
    for f in body["frames"]:
        data = (folder / f["file"]).read_bytes()
        assert hashlib.sha256(data).hexdigest() == f["sha256"]
        sums[f["file"]] = f["sha256"]
    for block in body["schedule"]:
        for p in block["patterns"]:
            assert sums[p["frame"]] == p["sha256"]
    return body


def test_one_template(run, tmp_path):
    dev = write_profile(tmp_path / "dev.toml")
    res = run("frames", CONE, "--device", dev, "--set", "size=12", "--exposure", 60, "--out", "f")
    assert res.exit_code == 0, res.output
    assert "step 1/1 cone (on-off)" in res.output and "wrote f/frame_0000.png" in res.output
    body = check_manifest(Path("f"))
    assert body["complete"] and body["provenance"]["units"] == "relative"
    exposure = body["schedule"][0]
    assert exposure["kind"] == "exposure" and len(exposure["patterns"]) == 8
    assert [p["channel"] for p in exposure["patterns"]][:2] == ["G0", "G1"]
    t = [p["exposure_us"] for p in exposure["patterns"]]
    assert t == [t[0] << k for k in range(8)]
    assert exposure["repetitions"] * sum(t) == pytest.approx(60e6, abs=255 * exposure["repetitions"])
    stages = [s["stage"] for s in body["steps"][0]["pipeline"]]
    assert stages == ["warp", "flat_field", "response", "quantise", "packing"]
    assert abs(body["steps"][0]["checks"]["lit_area"]["relative_error"]) < 0.01
    planes = unpack_bits(np.asarray(Image.open("f/frame_0000.png")))
    assert planes[7].any()  # full-scale lit mirrors


def test_shipped_sequence(run):
    res = run("frames", ROOT / "templates/sequences/three-shapes.toml", "--out", "seq")
    assert res.exit_code == 0, res.output
    body = check_manifest(Path("seq"))
    kinds = [(b["step"], b["kind"]) for b in body["schedule"]]
    assert kinds == [(0, "exposure"), (0, "wait"), (1, "exposure"), (1, "reset"), (1, "wait"),
                     (2, "exposure")]
    assert body["provenance"]["device"]["name"] == "DLP LightCrafter 4500"
    assert body["provenance"]["calibration"]["sha256"]
    assert body["steps"][1]["design"]["kind"] == "grey"
    for p in body["schedule"][2]["patterns"]:
        assert p["exposure_us"] <= 2_000_000


def test_sequence_with_camera_geometry_flat_and_preview(run, tmp_path):
    dev, grid, mm_to_px, mm_to_cam = setup()
    profile = write_profile(tmp_path / "dev.toml")
    assert run("projector", "checkerboard", "--device", profile, "--out", "board.png").exit_code == 0
    frame = np.asarray(Image.open("board.png"))
    Image.fromarray(render_camera(projected_radiance(grid, frame, mm_to_px), mm_to_cam, seed=1)).save("shot.png")
    Image.fromarray(render_camera(target_radiance(9, 6, 2.5), mm_to_cam, seed=2)).save("target.png")
    radiance, _ = vignette(grid, mm_to_px)
    Image.fromarray(render_camera(radiance, mm_to_cam, seed=3, bits=16)).save("flat.png")
    assert run("projector", "calibrate", "--device", profile, "--board", "board.png", "--photo",
               "shot.png", "--target", "target.png", "--target-square", 2.5,
               "--out", "geometry.json").exit_code == 0
    Path("seq.toml").write_text(f"""
device = "dev.toml"
geometry = "geometry.json"
calibration = "demo"
flat = "flat.png"
[[step]]
design = "{CONE.as_posix()}"
set = {{ size = 8.0 }}
offset_mm = [-5.0, 0.0]
exposure_s = 20.0
wait_s = 2.0
[[step]]
design = "{(ROOT / 'templates/disk/fig5a-ii-sphere.toml').as_posix()}"
set = {{ radius = 4.0, curvature_radius = 2.8 }}
offset_mm = [5.0, 0.0]
reset_s = 1.0
""")
    Path("dev.toml").write_text(Path(profile).read_text())
    res = run("frames", "seq.toml", "--out", "out", "--preview")
    assert res.exit_code == 0, res.output
    body = check_manifest(Path("out"))
    flat = body["steps"][0]["pipeline"][1]
    assert flat["source"] == str(Path("flat.png")) or flat["source"].endswith("flat.png")
    assert flat["usable_fraction_of_full_scale"] < 1.0
    assert body["steps"][1]["exposure"]["requested_us"] == 1_200_000_000  # the calibration's 20 min
    assert Image.open("out/preview.png").size == (640, 480)
    assert body["provenance"]["geometry"]["reprojection"]["rms_px"] < 0.5


def test_mask_and_disk_outputs_as_sources(run, tmp_path):
    dev = write_profile(tmp_path / "dev.toml")
    assert run("cone", "--size", 10, "--out", "cone.svg").exit_code == 0
    res = run("frames", "cone.svg", "--device", dev, "--exposure", 10, "--mode", "dither", "--out", "a")
    assert res.exit_code == 0, res.output
    body = check_manifest(Path("a"))
    assert body["schedule"][0]["patterns"][0]["bit_depth"] == 1
    assert run("disk", "sphere", "--radius", 5, "--curvature-radius", 3.5, "--calibration", "demo",
               "--dpi", 200, "--out", "cap.png", "--report").exit_code == 0
    res = run("frames", "cap.png", "--device", dev, "--exposure", 30, "--out", "b")
    assert res.exit_code == 0, res.output
    body = check_manifest(Path("b"))
    assert body["steps"][0]["design"]["kind"] == "grey"
    assert body["provenance"]["calibration"]["source"].endswith("(calibration_used)")


@pytest.mark.parametrize("args,needle", [
    (["--set", "size=60", "--exposure", 1], "leaves the 320 x 240 px projector field"),
    (["--exposure", 60, "--max-pattern-exposure", 9_000_000], "exceeds test 320x240's limit"),
    (["--exposure", 0.0001], "below test 320x240's minimum"),
    (["--dose", 5], "needs intensities in mW/cm2"),
    (["--exposure", 5, "--intensity", 500, "--calibration", "demo"], "usable maximum is 129.85"),
    (["--exposure", 5, "--mode", "grey", "--bits", 4], "needs mode 'bitplanes'"),
    (["--exposure", 5, "--set", "colour=3"], "not a key of pattern 'cone'"),
])
def test_bad_input_one_line_nothing_written(run, tmp_path, args, needle):
    dev = write_profile(tmp_path / "dev.toml")
    res = run("frames", CONE, "--device", dev, "--out", "f", *args)
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("maskgen: error:") and needle in lines[0]
    assert not Path("f").exists()


def test_unknown_device_key_and_sequence_step_options(run, tmp_path):
    bad = write_profile(tmp_path / "bad.toml", flux="3")
    res = run("frames", CONE, "--device", bad, "--exposure", 1, "--out", "f")
    assert res.exit_code == 2 and "unknown key(s) flux" in res.stderr and not Path("f").exists()
    res = run("frames", ROOT / "templates/sequences/three-shapes.toml", "--exposure", 3)
    assert res.exit_code == 2 and "--exposure apply to one design" in res.stderr


def test_interrupt_leaves_valid_frames_and_a_consistent_manifest(run, tmp_path, monkeypatch):
    dev = write_profile(tmp_path / "dev.toml", packing='"1bit"')  # one image per pattern
    real = frames_cli.atomic_write
    written = []

    def flaky(path, data, **kw):
        if Path(path).name.startswith("frame_") and len(written) == 1:
            raise KeyboardInterrupt
        out = real(path, data, **kw)
        if Path(path).name.startswith("frame_"):
            written.append(path)
        return out

    monkeypatch.setattr(frames_cli, "atomic_write", flaky)
    res = run("frames", CONE, "--device", dev, "--set", "size=8", "--exposure", 5, "--mode", "dither",
              "--reset", 1, "--out", "f", "--max-pattern-exposure", 1_000_000)
    # dither: the exposure plane is the first image, the reset plane would be the second
    assert res.exit_code == 130, res.output
    body = check_manifest(Path("f"))
    assert body["complete"] is False and len(body["frames"]) == 1
    assert [b["kind"] for b in body["schedule"]] == ["exposure"]
    assert sorted(p.name for p in Path("f").glob("frame_*")) == ["frame_0000.png"]
    assert not list(Path("f").glob(".*part*"))
