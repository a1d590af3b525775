import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from maskgen.check import check_layout
from maskgen.errors import PatternError
from maskgen.patterns import bistrip


@pytest.mark.parametrize("lam", [0.5, 0.8, 0.9, 0.99, 1 - 1e-9])
@pytest.mark.parametrize("nu", [0.25, 0.5, 2.0])
def test_zigzag_compatible(lam, nu):
    lay = bistrip(lam_par=lam, nu=nu, teeth=5)
    seg = lay.interfaces()
    assert len(seg) == 10
    assert lay.material.length_mismatch(seg[:, 1] - seg[:, 0]).max() < 1e-9
    assert lay.lit.area + lay.dark.area == pytest.approx(lay.sheet.area, rel=1e-12)
    assert lay.lit.area == pytest.approx(lay.sheet.area / 2, rel=1e-9)  # symmetric teeth
    assert lay.compatible and check_layout(lay).success


def test_zigzag_tips_alternate_half_omega():
    lay = bistrip(lam_par=0.8, teeth=4)
    omega = lay.material.cone_deficit_rad
    angles = [t.angle_rad for t in lay.tips]
    assert len(angles) == 7
    np.testing.assert_allclose(np.abs(angles), omega / 2, rtol=1e-9)
    assert all(a * b < 0 for a, b in zip(angles, angles[1:]))


def test_straight_join_labelled_incompatible():
    lay = bistrip(lam_par=0.8, join="straight")
    assert not lay.compatible
    assert any("INCOMPATIBLE" in n for n in lay.notes)
    result = check_layout(lay)
    assert not result.success
    assert result.max_mismatch == pytest.approx(lay.material.lam_perp - 1)


def test_pitch_with_partial_tooth():
    lay = bistrip(lam_par=0.8, pitch=3.0, height=10)
    seg = lay.interfaces()
    assert lay.material.length_mismatch(seg[:, 1] - seg[:, 0]).max() < 1e-9
    assert lay.params["teeth"] == pytest.approx(10 / 3)


def test_nu_zero_zigzag_is_straight_and_compatible():
    lay = bistrip(lam_par=0.8, nu=0.0)
    assert lay.compatible and check_layout(lay).success and lay.tips == ()


@pytest.mark.parametrize("kw,match", [({"teeth": 0}, "teeth"), ({"join": "curly"}, "join"),
                                      ({"lit_side": "up"}, "lit_side"), ({"pitch": -1}, "pitch"),
                                      ({"teeth": 1, "width": 2}, "pitch")])
def test_bad_input(kw, match):
    with pytest.raises(PatternError, match=match):
        bistrip(lam_par=0.8, **kw)


@settings(max_examples=60, deadline=None)
@given(lam=st.floats(0.3, 1 - 1e-9), nu=st.floats(0.1, 3.0), teeth=st.integers(1, 60),
       height=st.floats(1, 100))
def test_zigzag_property(lam, nu, teeth, height):
    gamma_ok = True
    try:
        lay = bistrip(lam_par=lam, nu=nu, teeth=teeth, height=height, width=height * 4 + 10)
    except PatternError:
        gamma_ok = False
    if gamma_ok:
        seg = lay.interfaces()
        assert lay.lit.is_valid
        assert lay.material.length_mismatch(seg[:, 1] - seg[:, 0]).max() < 1e-9
        assert lay.lit.area + lay.dark.area == pytest.approx(lay.sheet.area, rel=1e-9)
