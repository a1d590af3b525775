import functools
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from maskgen.cli.projector import read_board, resolve_device
from maskgen.projector.geometry import apply_homography
from tests.projector.conftest import (perspective, png_bytes, projected_radiance, render_camera,
                                      setup, target_radiance)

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


# -- multi-photo, lens-aware calibration and every bad option ------------------------------

from tests.projector.lens_rig import SMALL_POSITIONS, expose, frame_points, small_rig, true_error_px  # noqa: E402


def small_rig_files(run, tmp):
    """The small lens rig (800 x 600 camera, distortion) written as a profile, boards and photos."""
    rig = small_rig()
    profile = write_profile(Path(tmp) / "dev.toml")
    for i, pos in enumerate(SMALL_POSITIONS):
        res = run("projector", "checkerboard", "--device", profile, "--position", pos, "--out", f"{pos}.png")
        assert res.exit_code == 0, res.output
        assert read_board(f"{pos}.png", resolve_device(profile)).describe() == rig["boards"][pos].describe()
        Image.fromarray(expose(rig["clean"][pos], seed=40 + i)).save(f"shot-{pos}.png")
    Image.fromarray(expose(rig["clean"]["target"], seed=49)).save("target.png")
    return rig, profile


def test_calibrate_from_boards_at_three_positions(run, tmp_path):
    rig, profile = small_rig_files(run, tmp_path)
    args = ["projector", "calibrate", "--device", profile, "--target", "target.png",
            "--target-square", 3.5, "--out", "g.json"]
    for pos in SMALL_POSITIONS:
        args += ["--board", f"{pos}.png", "--photo", f"shot-{pos}.png"]
    res = run(*args)
    assert res.exit_code == 0, res.output
    assert "lens: radial from 1 target pose" in res.output and "3 photo(s) at 3 position(s)" in res.output
    assert "predicted error of the registration (1 sigma / 2 sigma)" in res.output
    assert "top-left" in res.output and " um" in res.output
    cal = json.loads(Path("g.json").read_text())
    assert cal["camera"]["photos"] == [f"shot-{p}.png" for p in SMALL_POSITIONS]
    assert cal["camera"]["lens"]["model"] == "radial" and len(cal["uncertainty"]["points"]) == 5
    _, pts = frame_points(rig["grid"])
    err = true_error_px(np.array(cal["homography_mm_to_px"]), rig["mm_to_px"], pts)
    assert err.max() < 0.1
    # one board, two shots: repeat shots, averaged
    res = run("projector", "calibrate", "--device", profile, "--target", "target.png", "--target-square",
              3.5, "--board", "centre.png", "--photo", "shot-centre.png", "--photo", "shot-centre.png",
              "--out", "twice.json", "--lens", "none")
    assert res.exit_code == 0, res.output
    assert "2 photo(s) at 1 position(s)" in res.output and "lens: none" in res.output


@functools.lru_cache(maxsize=None)
def _rig_pngs() -> tuple[bytes, bytes]:
    """PNG bytes of a board photo and a target photo of the conftest rig (rendered once)."""
    from maskgen.projector.checkerboard import board_frame, projector_board

    dev, grid, mm_to_px, mm_to_cam = setup()
    frame = board_frame(grid, projector_board(grid))
    shot = render_camera(projected_radiance(grid, frame, mm_to_px), mm_to_cam, seed=3)
    target = render_camera(target_radiance(9, 6, 2.5), mm_to_cam, seed=4)
    return png_bytes(shot), png_bytes(target)


def _bad(run, tmp, case):
    """Arguments (after 'projector') for one bad-input case; writes what it needs."""
    profile = write_profile(Path(tmp) / "dev.toml")
    cb = ["checkerboard", "--device", profile, "--out", "b.png"]
    if case.startswith("cb:"):
        option, value = case[3:].split("=", 1)
        return cb + [option, value]
    assert run("projector", *cb).exit_code == 0
    shot, target = _rig_pngs()
    Path("shot.png").write_bytes(shot)
    Path("target.png").write_bytes(target)
    good = ["calibrate", "--device", profile, "--board", "b.png", "--photo", "shot.png",
            "--target", "target.png", "--target-square", "2.5", "--out", "g.json"]
    if case.startswith("cal:"):
        option, value = case[4:].split("=", 1)
        if option in good:
            i = good.index(option)
            return good[:i] + [option, value] + good[i + 2:]
        return good + [option, value]
    if case == "text-photo":
        Path("notimage.png").write_text("not a png")
        return good[:5] + ["--photo", "notimage.png"] + good[7:]
    if case == "size-mismatch":
        Image.fromarray(np.zeros((240, 320), np.uint8)).save("small.png")
        return good[:7] + ["--target", "small.png"] + good[9:]
    if case == "blank-photo":
        Image.fromarray(np.full((480, 640), 120, np.uint8)).save("blank.png")
        return good[:5] + ["--photo", "blank.png"] + good[7:]
    if case == "not-a-board":
        return good[:3] + ["--board", "shot.png"] + good[5:]
    if case == "board-for-other-device":
        other = write_profile(Path(tmp) / "other.toml", 640, 480)
        assert run("projector", "checkerboard", "--device", other, "--out", "ob.png").exit_code == 0
        return good[:3] + ["--board", "ob.png"] + good[5:]
    if case == "boards-photos-mismatch":
        return good + ["--board", "b.png", "--board", "b.png", "--photo", "shot.png"]
    if case == "target-without-photo":
        return ["calibrate", "--device", profile, "--target", "target.png", "--target-square", "2.5",
                "--out", "g.json"]
    if case == "full-lens-one-pose":
        return good + ["--lens", "full"]
    if case == "moved-target":
        Image.fromarray(np.roll(np.asarray(Image.open("target.png")), 5, axis=1)).save("t2.png")
        return good + ["--target", "t2.png"]
    if case == "bad-csv":
        Path("p.csv").write_text("x_mm,y_mm,X_px,Y_px\n0,0,1,1\n0,zz,1,1\n")
        return good + ["--points", "p.csv"]
    raise AssertionError(case)


BAD = [
    ("cb:--corners=9y6", "must be NXxNY"), ("cb:--corners=9x6x2", "must be NXxNY"),
    ("cb:--corners=8x6", "one even and one odd"), ("cb:--corners=2x3", "[3, 100]"),
    ("cb:--corners=101x6", "[3, 100]"), ("cb:--square=0", "--square=0.0 must be"),
    ("cb:--square=-5", "must be a number > 0"), ("cb:--square=nan", "must be a number > 0"),
    ("cb:--square=inf", "must be a number > 0"), ("cb:--square=3", ">= 4 px"),
    ("cb:--square=500", "does not fit"), ("cb:--position=middle", "--position"),
    ("cb:--offset=1.5,0", "whole projector px"), ("cb:--offset=3", "DX,DY"),
    ("cb:--offset=a,b", "DX,DY"), ("cb:--offset=500,0", "must be in"),
    ("cb:--device=nosuchprojector", "neither a profile"),
    ("cal:--ransac=0", "--ransac=0.0 must be a number > 0 px"), ("cal:--ransac=-1", "--ransac"),
    ("cal:--ransac=nan", "--ransac=nan"), ("cal:--target-square=0", "--target-square=0.0"),
    ("cal:--target-square=inf", "--target-square=inf"),
    ("cal:--camera-mm-per-px=-1", "--camera-mm-per-px=-1.0"),
    ("cal:--target-corners=9by6", "--target-corners '9by6' must be NXxNY"),
    ("cal:--target-corners=2x2", "[3, 100]"), ("cal:--lens=fisheye", "--lens"),
    ("cal:--photo=missing.png", "no such file"), ("cal:--board=missing.png", "no such file"),
    ("cal:--target=missing.png", "no such file"), ("cal:--points=missing.csv", "no such file"),
    ("cal:--device=nosuchprojector", "neither a profile"),
    ("text-photo", "not a readable image"), ("size-mismatch", "differ in size"),
    ("blank-photo", "no 9x6 checkerboard"), ("not-a-board", "not a checkerboard frame"),
    ("board-for-other-device", "was made for"), ("boards-photos-mismatch", "3 --board and 2 --photo"),
    ("target-without-photo", "give --photo"), ("full-lens-one-pose", "at least 3 distinct poses"),
    ("moved-target", "moved by"), ("bad-csv", "line 3"),
]


@pytest.mark.parametrize("case,needle", BAD, ids=[c for c, _ in BAD])
def test_every_bad_option_is_one_line_exit_2(run, tmp_path, case, needle):
    args = _bad(run, tmp_path, case)
    for leftover in ("g.json",):
        assert not Path(leftover).exists()
    res = run("projector", *args)
    assert res.exit_code == 2, (res.output, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("maskgen: error:") and needle in lines[0], lines
    assert "Traceback" not in res.output and not Path("g.json").exists()


def test_a_camera_model_that_does_not_fit_exits_1_and_writes_nothing(run, tmp_path, monkeypatch):
    """Through a distorting lens with --lens none the target's corners miss the pinhole
    model by ~0.1 camera px RMS; with the acceptance threshold below that, the check fails."""
    import maskgen.projector.register as register_module

    rig, profile = small_rig_files(run, tmp_path)
    monkeypatch.setattr(register_module, "MAX_CAMERA_RMS_PX", 0.05)
    res = run("projector", "calibrate", "--device", profile, "--target", "target.png",
              "--target-square", 3.5, "--board", "centre.png", "--photo", "shot-centre.png",
              "--lens", "none", "--out", "g.json")
    assert res.exit_code == 1, res.output
    line = res.stderr.strip().splitlines()[-1]
    assert line.startswith("maskgen: error: calibration failed:") and "--lens" in line
    assert not Path("g.json").exists()
