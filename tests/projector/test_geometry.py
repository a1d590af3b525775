import numpy as np
import pytest

from maskgen.errors import GeometryError
from maskgen.projector.geometry import Homography, apply_homography, fit_homography
from tests.projector.conftest import perspective

TRUE = perspective(9.5, 4.0, (160, 120), tilt=(4e-4, -3e-4))


def _pairs(n=40, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    mm = rng.uniform(-12, 12, (n, 2))
    px = apply_homography(TRUE, mm) + rng.normal(0, noise, (n, 2))
    return mm, px


def test_exact_points_recover_the_homography():
    mm, px = _pairs()
    fit = fit_homography(mm, px)
    assert fit.success and fit.status == 0
    assert np.allclose(fit.homography.matrix, TRUE / TRUE[2, 2], rtol=1e-6, atol=1e-9)
    assert fit.rms_px < 1e-4 and fit.rms_um < 1e-2


def test_ransac_rejects_outliers():
    mm, px = _pairs(60, noise=0.1, seed=2)
    px[:6] += [25.0, -30.0]  # six gross mismatches
    fit = fit_homography(mm, px, ransac_px=1.0)
    assert fit.success and not fit.inliers[:6].any() and fit.inliers[6:].all()
    probe = np.array([[0.0, 0.0], [10.0, -8.0]])
    err = np.linalg.norm(fit.homography.to_px(probe) - apply_homography(TRUE, probe), axis=1)
    assert err.max() < 0.2
    # um error is the px error times the local scale (~105 um per px here)
    assert fit.rms_um == pytest.approx(fit.rms_px * 1000 / 9.5, rel=0.3)


def test_poor_fit_is_a_result_not_an_exception():
    mm, px = _pairs(30, noise=5.0, seed=4)
    fit = fit_homography(mm, px, ransac_px=1.0)
    assert not fit.success and fit.status in (1, 2) and fit.message


@pytest.mark.parametrize("mm,needle", [
    (np.array([[0, 0], [1, 0], [0, 1.0]]), "3 pair(s)"),
    (np.array([[0, 0], [1, 1], [2, 2], [3, 3], [4, 4.0]]), "collinear"),
    (np.array([[0, 0], [1, 0], [0, 1], [0, 1.0]]), "repeated"),
    (np.array([[0, 0], [1, 0], [2, 0], [0, 1.0]]), "three of the four"),
    (np.array([[0, 0], [1, 0], [np.nan, 0], [0, 1.0]]), "finite"),
])
def test_degenerate_points_are_refused(mm, needle):
    px = apply_homography(TRUE, np.nan_to_num(mm))
    with pytest.raises(GeometryError) as info:
        fit_homography(mm, px)
    assert needle in str(info.value)


def test_local_scale_matches_finite_differences():
    h = Homography(TRUE)
    p = np.array([[100.0, 80.0], [250.0, 30.0]])
    eps = 1e-4
    for q in p:
        jx = (h.to_mm(q + [eps, 0]) - h.to_mm(q - [eps, 0])) / (2 * eps)
        jy = (h.to_mm(q + [0, eps]) - h.to_mm(q - [0, eps])) / (2 * eps)
        det = abs(jx[0] * jy[1] - jx[1] * jy[0])
        assert h.mm2_per_px2(q) == pytest.approx(det, rel=1e-6)
    assert np.allclose(h.to_mm(h.to_px(p)), p)


def test_singular_matrix_refused():
    with pytest.raises(GeometryError, match="singular"):
        Homography(np.array([[1.0, 2, 3], [2, 4, 6], [0, 0, 1]]))
