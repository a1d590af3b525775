import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from maskgen.cli.projector import read_board, resolve_device
from maskgen.projector.geometry import apply_homography
from tests.projector.conftest import (perspective, projected_radiance, render_camera, setup,
                                      target_radiance)

ROOT = Path(__file__).resolve().parents[2]


def write_profile(path, width=320, height=240, layout="orthogonal", **extra):
    lines = {"name": f'"test {width}x{height}"', "width_px": width, "height_px": height,
             "pixel_layout": f'"{layout}"', "pitch_um": 7.6, "bit_depths": "[1, 2, 3, 4, 5, 6, 7, 8]",
             "packing": '"rgb24"', "max_exposure_us": 2000000, "min_exposure_us": 100,
             "frame_rate_hz": 120.0, "mm_per_px": 0.1, **extra}
    Path(path).write_text("".join(f"{k} = {v}  # test\n" for k, v in lines.items()))
    return str(path)


def rig_photos(tmp, layout="orthogonal", size=(320, 240)):
    """Profile, board frame and synthetic photos of a known rig, written into ``tmp``."""
    dev, grid, mm_to_px, mm_to_cam = setup(layout, *size)
    profile = write_profile(Path(tmp) / "dev.toml", *size, layout)
    return profile, mm_to_px, mm_to_cam


def test_checkerboard_frame(run):
    res = run("projector", "checkerboard", "--device", "lcr4500", "--out", "board.png")
    assert res.exit_code == 0, res.output
    image = Image.open("board.png")
    assert image.size == (912, 1140) and image.mode == "L"
    meta = json.loads(image.info["maskgen"])
    assert len(meta["corners_px"]) == 54 and meta["device"]["pixel_layout"] == "diamond"
    board = read_board("board.png", resolve_device("lcr4500"))
    assert (board.nx, board.ny) == (9, 6)
    again = run("projector", "checkerboard", "--device", "lcr4500", "--out", "board.png")
    assert again.exit_code == 2 and "--force" in again.stderr


def test_calibrate_from_synthetic_photos(run, tmp_path):
    profile, mm_to_px, mm_to_cam = rig_photos(tmp_path)
    assert run("projector", "checkerboard", "--device", profile, "--out", "board.png").exit_code == 0
    dev = resolve_device(profile)
    board = read_board("board.png", dev)
    frame = np.asarray(Image.open("board.png"))
    shot = render_camera(projected_radiance(dev.grid, frame, mm_to_px), mm_to_cam, noise=0.02, seed=3)
    target = render_camera(target_radiance(9, 6, 2.5), mm_to_cam, noise=0.02, seed=4)
    Image.fromarray(shot).save("shot.png")
    Image.fromarray(target).save("target.png")
    res = run("projector", "calibrate", "--device", profile, "--board", "board.png", "--photo",
              "shot.png", "--target", "target.png", "--target-square", 2.5, "--out", "geometry.json")
    assert res.exit_code == 0, res.output
    assert "reprojection error: RMS" in res.output and " um" in res.output
    cal = json.loads(Path("geometry.json").read_text())
    assert cal["reprojection"]["rms_px"] < 0.5 and cal["camera"]["photo"] == "shot.png"
    fit = np.array(cal["homography_mm_to_px"])
    probe = np.array([[0.0, 0.0], [8.0, -6.0], [-10.0, 7.0]])
    assert np.abs(apply_homography(fit, probe) - apply_homography(mm_to_px, probe)).max() < 0.5
    # photo and user pairs together; a mistyped pair is rejected by RANSAC
    mm = np.array([[-9.0, -6.0], [9.0, -6.0], [0.0, 7.0], [5.0, 5.0]])
    px = apply_homography(mm_to_px, mm)
    px[3] += [40.0, 0.0]
    Path("pairs.csv").write_text("x_mm,y_mm,X_px,Y_px\n" + "\n".join(
        f"{a},{b},{c},{d}" for (a, b), (c, d) in zip(mm, px)) + "\n")
    res = run("projector", "calibrate", "--device", profile, "--board", "board.png", "--photo",
              "shot.png", "--target", "target.png", "--target-square", 2.5, "--points", "pairs.csv",
              "--out", "both.json", "--ransac", 3.0)
    assert res.exit_code == 0, res.output
    both = json.loads(Path("both.json").read_text())
    assert both["reprojection"]["points"] == 58 and both["reprojection"]["inliers"] == 57
    assert both["points"]["inlier"][-1] is False
    assert both["points"]["source"][-1] == "points pairs.csv"


def test_calibrate_from_point_pairs(run, tmp_path):
    profile = write_profile(tmp_path / "dev.toml")
    truth = perspective(10.0, 3.0, (160, 120), tilt=(1e-4, 2e-4))
    mm = np.array([[x, y] for x in (-10, 0, 10) for y in (-8, 0, 8)], float)
    px = apply_homography(truth, mm)
    rows = "\n".join(f"{a},{b},{c},{d}" for (a, b), (c, d) in zip(mm, px))
    Path("pairs.csv").write_text("x_mm,y_mm,X_px,Y_px\n" + rows + "\n")
    res = run("projector", "calibrate", "--device", profile, "--points", "pairs.csv", "--out", "g.json")
    assert res.exit_code == 0, res.output
    assert json.loads(Path("g.json").read_text())["camera"] is None


@pytest.mark.parametrize("case,needle", [
    ("blank", "no 9x6 checkerboard"),
    ("collinear", "collinear"),
    ("three", "at least 4 points"),
    ("unknown_key", "unknown key(s) colour"),
    ("no_device", "neither a profile"),
    ("no_source", "--photo"),
])
def test_calibrate_bad_input_one_line_nothing_written(run, tmp_path, case, needle):
    profile = write_profile(tmp_path / "dev.toml")
    args = ["projector", "calibrate", "--device", profile, "--out", "g.json"]
    if case == "blank":
        assert run("projector", "checkerboard", "--device", profile, "--out", "board.png").exit_code == 0
        Image.fromarray(np.full((480, 640), 120, np.uint8)).save("blank.png")
        args += ["--board", "board.png", "--photo", "blank.png", "--camera-mm-per-px", 0.05]
    elif case in ("collinear", "three"):
        pts = [(i, i, 10 * i, 10 * i) for i in range(5)] if case == "collinear" else \
            [(0, 0, 1, 1), (1, 0, 2, 1), (0, 1, 1, 2)]
        Path("p.csv").write_text("x_mm,y_mm,X_px,Y_px\n" + "\n".join(",".join(map(str, p)) for p in pts))
        args += ["--points", "p.csv"]
    elif case == "unknown_key":
        args[3] = write_profile(tmp_path / "bad.toml", colour='"blue"')
        args += ["--points", "p.csv"]
    elif case == "no_device":
        args[3] = "nosuchprojector"
    res = run(*args)
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("maskgen: error:") and needle in lines[0]
    assert not Path("g.json").exists()
