"""Acceptance: a synthetic camera-projector rig is recovered to < 0.5 px."""
import numpy as np
import pytest

from maskgen.errors import FileFormatError, GeometryError
from maskgen.projector.checkerboard import (Checkerboard, PatternNotFoundError, board_frame,
                                            projector_board)
from maskgen.projector.geometry import apply_homography
from maskgen.projector.registration import (board_point_pairs, calibrate_geometry, loads_geometry,
                                            parse_point_pairs, scale_camera_homography,
                                            target_camera_homography)
from tests.projector.conftest import (projected_radiance, render_camera, setup, target_radiance)


def _true_error(fit, mm_to_px, board):
    """Largest |H_fit - H_true| over a dense grid on the board, projector px."""
    x0, y0 = board.x0, board.y0
    w, h = board.size
    xs, ys = np.meshgrid(np.linspace(x0, x0 + w, 25), np.linspace(y0, y0 + h, 25))
    px = np.stack([xs, ys], -1).reshape(-1, 2)
    mm = apply_homography(np.linalg.inv(mm_to_px), px)
    return float(np.linalg.norm(fit.homography.to_px(mm) - px, axis=1).max())


@pytest.mark.parametrize("layout,size", [("orthogonal", (320, 240)), ("diamond", (320, 480))])
def test_synthetic_rig_recovered_below_half_a_pixel(layout, size):
    dev, grid, mm_to_px, mm_to_cam = setup(layout, *size)
    board = projector_board(grid)
    frame = board_frame(grid, board)
    photo = render_camera(projected_radiance(grid, frame, mm_to_px), mm_to_cam, noise=0.02,
                          blur_px=1.2, seed=11)
    target = render_camera(target_radiance(9, 6, 2.5), mm_to_cam, noise=0.02, blur_px=1.2, seed=12)
    camera, info = target_camera_homography(target, 9, 6, 2.5)
    assert info["rms_px"] < 0.5
    mm, px = board_point_pairs(photo, board, camera)
    cal, fit = calibrate_geometry({"name": dev.name}, [("board", mm, px)], camera=camera,
                                  camera_size_px=(640, 480))
    assert fit.success and fit.rms_px < 0.5
    assert _true_error(fit, mm_to_px, board) < 0.5
    again = loads_geometry(cal.dumps(), "cal.json")
    assert np.allclose(again.homography.matrix, fit.homography.matrix)
    assert np.allclose(again.camera, camera)


def test_camera_scale_instead_of_target():
    dev, grid, mm_to_px, _ = setup()
    mm_to_cam, _ = scale_camera_homography(1 / 17.0, 640, 480)
    board = projector_board(grid)
    photo = render_camera(projected_radiance(grid, board_frame(grid, board), mm_to_px), mm_to_cam,
                          noise=0.01, seed=5)
    mm, px = board_point_pairs(photo, board, mm_to_cam)
    _, fit = calibrate_geometry({}, [("board", mm, px)])
    assert _true_error(fit, mm_to_px, board) < 0.5


def test_mirrored_view():
    dev, grid, mm_to_px, mm_to_cam = setup()
    flip = np.diag([-1.0, 1.0, 1.0]) @ mm_to_px  # the projector image arrives mirrored
    flip = np.array([[1.0, 0, grid.plane_size[0]], [0, 1, 0], [0, 0, 1]]) @ flip
    board = projector_board(grid)
    photo = render_camera(projected_radiance(grid, board_frame(grid, board), flip), mm_to_cam, seed=6)
    mm, px = board_point_pairs(photo, board, mm_to_cam, mirrored=True)
    _, fit = calibrate_geometry({}, [("board", mm, px)])
    assert _true_error(fit, flip, board) < 0.5


def test_no_board_in_the_photo():
    blank = np.full((480, 640), 128, np.uint8)
    with pytest.raises(PatternNotFoundError, match="no 9x6 checkerboard"):
        target_camera_homography(blank, 9, 6, 2.5, source="empty.png")


def test_board_needs_one_odd_count():
    with pytest.raises(GeometryError, match="one even and one odd"):
        Checkerboard(8, 6)


def test_point_pairs_csv():
    mm, px = parse_point_pairs("# pairs\nx_mm,y_mm,X_px,Y_px\n0,0,10,20\n1,2,30,40.5\n")
    assert mm.tolist() == [[0, 0], [1, 2]] and px.tolist() == [[10, 20], [30, 40.5]]
    with pytest.raises(FileFormatError, match="missing column"):
        parse_point_pairs("x,y\n1,2\n")
    with pytest.raises(FileFormatError, match="line 3"):
        parse_point_pairs("x_mm,y_mm,X_px,Y_px\n0,0,1,1\n0,a,1,1\n")


def test_degenerate_user_points_refused():
    mm = np.array([[0, 0], [1, 1], [2, 2], [3, 3.0]])
    with pytest.raises(GeometryError, match="collinear"):
        calibrate_geometry({}, [("csv", mm, mm * 10)])


# -- lens, joint fit and uncertainty ----------------------------------------------------

import json  # noqa: E402

from maskgen.projector import bundle  # noqa: E402
from maskgen.projector.camera import CameraLens, CameraView, as_camera_view, fit_lens  # noqa: E402
from maskgen.projector.checkerboard import _reseed_outliers, detect_corners  # noqa: E402
from maskgen.projector.flatfield import flat_from_photo  # noqa: E402
from maskgen.projector.geometry import Homography  # noqa: E402
from maskgen.projector.register import Photo, register  # noqa: E402
from tests.projector.lens_rig import (SMALL_POSITIONS, PinholeCamera, expose, frame_points,  # noqa: E402
                                      render_clean, rotation, small_rig, true_error_px)


def _lens():
    return CameraLens(np.array([[900.0, 0, 405.0], [0, 900.0, 296.0], [0, 0, 1]]),
                      np.array([-0.12, 0.05, 4e-4, -3e-4, 0.0]))


def test_distortion_roundtrip_and_view():
    lens = _lens()
    pts = np.random.default_rng(1).uniform([0, 0], [800, 600], (500, 2))
    assert np.abs(lens.distort(lens.undistort(pts)) - pts).max() < 1e-9
    assert np.abs(lens.undistort(lens.distort(pts)) - pts).max() < 1e-9
    assert np.abs(lens.distort(pts) - pts).max() > 5  # a real lens bends by pixels here
    view = CameraView(np.array([[20.0, 1.0, 400], [-0.5, -20.0, 300], [1e-4, 0, 1]]), lens, (800, 600))
    mm = np.array([[1.0, 2.0], [-9.0, 7.0]])
    assert np.allclose(view.to_mm(view.to_camera(mm)), mm, atol=1e-9)
    assert np.allclose(np.asarray(view), view.homography)  # old code sees the homography
    plain = as_camera_view(view.homography)
    assert plain.lens is None and np.allclose(plain.to_camera(mm), apply_homography(view.homography, mm))


def _views(lens, poses, rng, noise=0.02):
    """Target corners (9x6, 5 mm) seen in camera poses: (board mm, raw px) per pose."""
    board = Checkerboard(9, 6, 5.0).corners()
    cam = PinholeCamera(size=(800, 600), f_px=lens.camera_matrix[0, 0], principal=(0, 0),
                        tilt_deg=(0, 0, 0), height_mm=60.0)
    out = []
    for rot, origin in poses:
        h = cam.plane_homography(rotation(*rot), origin)
        out.append((board, lens.distort(apply_homography(h, board)) + rng.normal(0, noise, board.shape)))
    return out


def test_fit_lens_full_with_three_poses_radial_with_one():
    truth = CameraLens(np.array([[900.0, 0, 399.5], [0, 900.0, 299.5], [0, 0, 1]]),
                       np.array([-0.12, 0.05, 0, 0, 0]))
    rng = np.random.default_rng(2)
    poses = [((0, 0, 0), (-25, -17, 0)), ((20, 0, 5), (-25, -15, 10)), ((0, -20, -5), (-22, -17, 5)),
             ((-15, 12, 0), (-25, -20, 0))]
    lens, info = fit_lens(_views(truth, poses, rng), (800, 600), model="full", poses=4)
    assert info["fitted"] == ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"]
    assert abs(lens.camera_matrix[0, 0] / 900.0 - 1) < 0.02 and abs(lens.distortion[0] + 0.12) < 0.02
    pts = np.random.default_rng(3).uniform([150, 120], [650, 480], (200, 2))
    assert np.abs(lens.undistort(pts) - truth.undistort(pts)).max() < 0.5
    one, info = fit_lens(_views(truth, poses[:1], rng), (800, 600), model="radial", poses=1)
    assert info["fitted"] == ["k1", "k2"] and info["fixed"]["f"] == 800.0 and "note" in info
    with pytest.raises(GeometryError, match="at least 3 distinct poses"):
        fit_lens(_views(truth, poses[:2], rng), (800, 600), model="full", poses=2)


def test_joint_covariance_matches_the_scatter_of_refits():
    """The linearised covariance predicts the spread of the registration at the field
    corners over noise draws (point level, no images)."""
    lens = _lens()
    h_cam = np.array([[21.0, 0.8, 402.0], [0.6, -20.5, 301.0], [2e-4, -1e-4, 1.0]])
    h_px = Homography(np.array([[10.0, 0.3, 160.0], [0.2, -10.1, 120.0], [1e-4, 2e-4, 1.0]]))
    g = h_cam @ h_px.inverse_matrix
    target = Checkerboard(9, 6, 3.5)
    mm = target.corners() - [17.5, 12.25]
    board = Checkerboard(9, 6, 17.0, 100.0, 60.0).corners()
    names, pts = frame_points(small_rig_grid())
    rng = np.random.default_rng(4)
    errors, sigmas = [], []
    for _ in range(30):
        obs = [bundle.Observation("target", "t", bundle.CAMERA, mm, lens.distort(apply_homography(h_cam, mm))
                                  + rng.normal(0, 0.05, mm.shape)),
               bundle.Observation("board", "b", bundle.PROJECTOR, board,
                                  lens.distort(apply_homography(g, board)) + rng.normal(0, 0.05, board.shape))]
        start = CameraLens(lens.camera_matrix, np.zeros(5))
        fit = bundle.fit_joint(obs, lens=start, terms=("k1", "k2", "p1", "p2"),
                               initial={bundle.CAMERA: h_cam, bundle.PROJECTOR: g}, passes=1)
        assert fit.success and abs(fit.sigma["board"] / 0.05 - 1) < 0.3
        errors.append(true_error_px(fit.mm_to_px(), h_px.matrix, pts))
        sigmas.append(np.sqrt(np.trace(bundle.position_covariance(fit, pts), axis1=1, axis2=2)))
    ratio = (np.array(errors) ** 2).mean(0) / (np.array(sigmas) ** 2).mean(0)
    assert np.all((ratio > 0.6) & (ratio < 1.6)), ratio
    assert (np.array(errors) <= 2 * np.array(sigmas)).mean() >= 0.9


def small_rig_grid():
    from tests.projector.conftest import small_device
    return small_device(320, 240, "orthogonal").grid


def _register(rig, positions, *, seed=0, lens="auto", **kw):
    boards = [(Photo(p, expose(rig["clean"][p], seed=seed * 10 + i)), rig["boards"][p])
              for i, p in enumerate(positions)]
    target = Photo("target", expose(rig["clean"]["target"], seed=seed * 10 + 9))
    return register({"name": "test"}, rig["grid"].field_box, boards=boards, targets=[target],
                    target_board=rig["target"], lens=lens, **kw)


def test_three_board_positions_through_a_distorting_lens():
    rig = small_rig()
    names, pts = frame_points(rig["grid"])
    res = _register(rig, SMALL_POSITIONS, seed=1)
    assert res.success and res.calibration.camera_model["lens"]["model"] == "radial"
    err = true_error_px(res.calibration.homography.matrix, rig["mm_to_px"], pts)
    two_sigma = np.array([p["two_sigma_px"] for p in res.uncertainty["points"]])
    assert err.max() < 0.1 and np.all(err <= two_sigma)
    assert res.uncertainty["points"][0]["sigma_um"] == pytest.approx(
        res.uncertainty["points"][0]["sigma_px"] * 1000 * res.calibration.homography.mm_per_px(pts[0]))
    # without a lens model the same photos miss by a third of a pixel, and say so
    plain = _register(rig, SMALL_POSITIONS, seed=1, lens="none")
    assert true_error_px(plain.calibration.homography.matrix, rig["mm_to_px"], pts).max() > 0.2
    assert plain.joint.rms["target"] > 3 * res.joint.rms["target"]


def test_one_photo_true_error_within_the_stated_two_sigma():
    rig = small_rig()
    names, pts = frame_points(rig["grid"])
    inside = []
    for seed in range(4):
        res = _register(rig, ["centre"], seed=seed)
        err = true_error_px(res.calibration.homography.matrix, rig["mm_to_px"], pts)
        inside += list(err <= [p["two_sigma_px"] for p in res.uncertainty["points"]])
    assert np.mean(inside) >= 0.9


def test_repeat_shots_are_averaged_and_the_geometry_json_keeps_it_all():
    rig = small_rig()
    res = _register(rig, ["centre", "centre"], seed=2, photo_refs=["a.png", "b.png"])
    boards = res.calibration.camera_model["boards"]
    assert boards["shots"] == 2 and boards["positions"] == 1 and boards["repeat_scatter_px"] > 0
    again = loads_geometry(res.calibration.dumps(), "g.json")
    assert again.photos == ("a.png", "b.png") and again.photo == "a.png"
    assert np.allclose(again.camera.lens.distortion, res.calibration.camera.lens.distortion)
    assert again.uncertainty["points"][4]["point"] == "centre"
    raw = np.array([[10.0, 20.0], [700.0, 500.0]])
    assert np.allclose(again.camera.to_mm(raw), res.calibration.camera.to_mm(raw))
    data = json.loads(res.calibration.dumps())
    assert data["schema_version"] == 2 and data["camera"]["lens"]["model"] == "radial"
    assert "k1" in data["camera"]["lens"]["distortion"] and len(data["points"]["mm"]) == 108


def test_schema_1_geometry_still_loads():
    old = {"schema": "maskgen-projector-geometry", "schema_version": 1, "maskgen_version": "0.1",
           "device": {"name": "x"}, "homography_mm_to_px": [[10, 0, 5], [0, -10, 7], [0, 0, 1]],
           "reprojection": {"rms_px": 0.1}, "points": {"mm": [], "px": []},
           "camera": {"homography_mm_to_camera": [[17, 0, 320], [0, -17, 240], [0, 0, 1]],
                      "size_px": [640, 480], "model": {"method": "camera scale"}, "photo": "shot.png"}}
    cal = loads_geometry(json.dumps(old).encode(), "old.json")
    assert cal.camera.lens is None and cal.photos == ("shot.png",) and cal.uncertainty is None
    assert np.allclose(np.asarray(cal.camera), old["camera"]["homography_mm_to_camera"])


def test_a_moved_target_and_mixed_photo_sizes_are_refused():
    rig = small_rig()
    t0 = Photo("t0", expose(rig["clean"]["target"], seed=1))
    moved = Photo("t1", np.roll(expose(rig["clean"]["target"], seed=2), 4, axis=1))
    board = [(Photo("b", expose(rig["clean"]["centre"], seed=3)), rig["boards"]["centre"])]
    with pytest.raises(GeometryError, match="moved by"):
        register({}, rig["grid"].field_box, boards=board, targets=[t0, moved], target_board=rig["target"])
    small = Photo("small", np.zeros((480, 640), np.uint8))
    with pytest.raises(GeometryError, match="differ in size"):
        register({}, rig["grid"].field_box, boards=board, targets=[small], target_board=rig["target"])


def test_point_pairs_only_state_an_uncertainty():
    truth = Homography(np.array([[10.0, 0.2, 160.0], [0.1, -10.0, 120.0], [1e-4, 0.0, 1.0]]))
    mm = np.array([[x, y] for x in (-12, -4, 4, 12) for y in (-9, 0, 9)], float)
    px = truth.to_px(mm) + np.random.default_rng(5).normal(0, 0.05, mm.shape)
    res = register({}, (0, 0, 320, 240), pairs=[("csv", mm, px)])
    assert res.success and res.calibration.camera is None
    assert 0.01 < res.uncertainty["points"][0]["sigma_px"] < 0.2
    exact4 = register({}, (0, 0, 320, 240), pairs=[("csv", mm[[0, 2, 9, 11]], truth.to_px(mm[[0, 2, 9, 11]]))])
    assert exact4.uncertainty is None


def test_a_misdetected_corner_is_reseeded_from_its_neighbours():
    board = Checkerboard(9, 6, 30.0)
    h = np.array([[1.1, 0.05, 40.0], [-0.03, 1.0, 25.0], [2e-4, 1e-4, 1.0]])
    grid = apply_homography(h, board.corners()).reshape(6, 9, 2)
    bad = grid.copy()
    bad[4, 5] += [6.5, -2.0]
    fixed = _reseed_outliers(bad, 30.0)
    assert np.abs(fixed[4, 5] - grid[4, 5]).max() < 0.05
    assert np.array_equal(np.delete(fixed.reshape(-1, 2), 41, 0), np.delete(bad.reshape(-1, 2), 41, 0))


def test_board_positions_cover_the_field_and_offsets_are_checked():
    grid = small_rig_grid()
    x0, y0, x1, y1 = grid.field_box
    for pos in ("top-left", "top-right", "bottom-left", "bottom-right"):
        b = projector_board(grid, position=pos)
        bx, by = b.size
        assert b.x0 - b.square >= x0 - 0.5 and b.x0 + bx + b.square <= x1 + 0.5
        assert b.y0 - b.square >= y0 - 0.5 and b.y0 + by + b.square <= y1 + 0.5
    tl, br = projector_board(grid, position="top-left"), projector_board(grid, position="bottom-right")
    assert tl.x0 < 0.25 * x1 and br.x0 + br.size[0] > 0.75 * x1
    assert projector_board(grid, position="top-left", offset_px=(5, 3)).x0 == tl.x0 + 5
    with pytest.raises(GeometryError, match="must be in"):
        projector_board(grid, offset_px=(200, 0))
    with pytest.raises(GeometryError, match="whole projector px"):
        projector_board(grid, offset_px=(1.5, 0))
    with pytest.raises(GeometryError, match="position"):
        projector_board(grid, position="middle")


def test_flat_field_photo_is_sampled_where_the_lens_puts_each_mirror():
    """A photo whose value is its own raw x coordinate shows where flat_from_photo looked
    for each mirror: through the lens model exactly at the distorted position; through
    the bare homography (what a lens-blind mapping does) pixels away at the field's edge."""
    rig = small_rig()
    grid, view = rig["grid"], rig["view"]
    w, h = view.size_px
    photo = np.broadcast_to(np.arange(w, dtype=float) + 0.5, (h, w))
    homography = Homography(rig["mm_to_px"])
    truth = view.to_camera(homography.to_mm(grid.mirror_centres()))[..., 0]
    misses = []
    for camera in (view, np.asarray(view)):
        flat = flat_from_photo(photo, grid, homography, camera, smooth_px=0.0)
        looked = flat.raw * truth.max() / flat.raw.max()
        misses.append(np.abs(looked - truth).max())
    assert misses[0] < 0.01 and misses[1] > 1.0, misses


def test_preview_draws_the_design_where_the_lens_shows_it():
    import io

    from PIL import Image
    from shapely.geometry import MultiPolygon, box

    from maskgen.calibration.response import LinearResponse
    from maskgen.projector.designs import from_outline
    from maskgen.projector.frames import FrameOptions, render_frame
    from maskgen.projector.preview import preview_png

    rig = small_rig()
    grid, view = rig["grid"], rig["view"]
    homography = Homography(rig["mm_to_px"])
    sheet = box(10.0, 7.0, 14.0, 10.0)  # near the field's top-right corner, fully lit
    design = from_outline(sheet, MultiPolygon([sheet]), name="patch")
    frame = render_frame(design, grid, homography, LinearResponse(1.0), None, FrameOptions())
    photo = np.full(view.size_px[::-1], 60, np.uint8)

    def preview(camera):
        blob = preview_png(photo, [(design, frame)], grid, homography, camera)
        return np.asarray(Image.open(io.BytesIO(blob))).astype(int)

    rgb, naive = preview(view), preview(np.asarray(view))
    at = lambda img, mm: img[int(view.to_camera(np.array(mm))[1]), int(view.to_camera(np.array(mm))[0])]  # noqa: E731
    assert at(rgb, [11.0, 8.0])[0] > 150 and at(rgb, [13.7, 9.7])[0] > 150  # inside: coloured
    assert np.all(np.abs(at(rgb, [14.5, 10.5]) - 60) < 2)  # outside the sheet: the photo
    shift = np.linalg.norm(view.to_camera(np.array([14.0, 10.0])) -
                           apply_homography(view.homography, np.array([14.0, 10.0])))
    assert shift > 1.0 and (np.abs(rgb - naive).max(axis=2) > 30).sum() > 20
