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
