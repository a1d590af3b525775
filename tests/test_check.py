import math

import numpy as np
import pytest
from shapely.geometry import Polygon, box

from maskgen.check import check_geometry, check_layout
from maskgen.errors import MaskgenError
from maskgen.material import Material
from maskgen.patterns import anticone, array, bistrip, cone, snap


def wedge_mask(theta_deg, l=10.0):
    """Hand-made cone mask: wedges containing y bounded by rays at theta_deg to x."""
    t = math.tan(math.radians(theta_deg))
    top = Polygon([(0, 0), (l / t, l), (-l / t, l)])
    bottom = Polygon([(0, 0), (-l / t, -l), (l / t, -l)])
    return top.union(bottom), box(-l, -l, l, l)


@pytest.mark.parametrize("layout", [cone(lam_par=0.8), anticone(lam_par=0.8),
                                    array(lam_par=0.8, nx=3, ny=2), bistrip(lam_par=0.8),
                                    snap(np.column_stack([5 * np.cos(np.linspace(0, 2 * np.pi, 100)),
                                                          3 * np.sin(np.linspace(0, 2 * np.pi, 100))]),
                                         lam_par=0.8, tooth=0.7)],
                         ids=["cone", "anticone", "array", "bistrip", "snap"])
def test_library_patterns_pass(layout):
    result = check_layout(layout)
    assert result.success, result.message
    assert result.max_angle_error_deg < 1e-9 and result.max_mismatch < 1e-9


def test_straight_join_fails():
    result = check_layout(bistrip(lam_par=0.8, join="straight"))
    assert not result.success
    off = result.offenders()
    assert len(off) == 1 and off[0]["angle_deg"] == pytest.approx(90.0)


def test_hand_mask_five_degrees_off_fails_and_exact_passes():
    m = Material(0.8, 0.5)
    lit, sheet = wedge_mask(m.theta_deg + 5.0)
    bad = check_geometry(lit, sheet, m)
    assert not bad.success and bad.n_offenders == 4
    np.testing.assert_allclose(bad.angle_error_deg[bad.offender], 5.0, atol=1e-9)
    lit, sheet = wedge_mask(m.theta_deg)
    assert check_geometry(lit, sheet, m).success


def test_mismatch_of_off_angle_is_the_metric_length_change():
    m = Material(0.8, 0.5)
    phi = m.theta_rad + math.radians(5)
    lit, sheet = wedge_mask(math.degrees(phi))
    res = check_geometry(lit, sheet, m)
    expected = math.sqrt(m.lam_par**2 * math.cos(phi) ** 2 + m.lam_perp**2 * math.sin(phi) ** 2) - 1
    np.testing.assert_allclose(res.mismatch, abs(expected), rtol=1e-12)


def test_tolerances_validated_and_director_rotation():
    lit, sheet = wedge_mask(Material(0.8).theta_deg)
    with pytest.raises(MaskgenError, match="angle_tol_deg"):
        check_geometry(lit, sheet, Material(0.8), angle_tol_deg=-1)
    # the same mask rotated by 30 deg passes only with the director rotated with it
    from shapely import affinity

    rl, rs = affinity.rotate(lit, 30, origin=(0, 0)), affinity.rotate(sheet, 30, origin=(0, 0))
    assert not check_geometry(rl, rs, Material(0.8)).success
    assert check_geometry(rl, rs, Material(0.8), director_rad=math.radians(30)).success


def test_short_segments_ignored_and_counted():
    m = Material(0.8)
    lit = Polygon([(0, 0), (5, 0.0), (5, 1e-4), (5.0005, 5), (0, 5)])
    res = check_geometry(lit, box(-10, -10, 10, 10), m, min_length_mm=1e-3)
    assert res.ignored_short == 1


def test_geometry_that_cannot_be_measured_is_refused():
    from maskgen.errors import UnmeasurableError

    bowtie = Polygon([(10, 10), (30, 30), (30, 10), (10, 30)])
    sheet = box(0, 0, 40, 40)
    assert not check_geometry(bowtie, sheet, Material(0.8)).success
    far = Polygon([(1e300, 1e300), (2e300, 1e300), (1e300, 2e300)])
    with pytest.raises(UnmeasurableError, match="could not measure: geometry: a lit vertex"):
        check_geometry(bowtie.union(far), sheet, Material(0.8))
    with pytest.raises(UnmeasurableError, match="spans"):
        check_geometry(bowtie, box(0, 0, 1e5, 1e5), Material(0.8))


def test_stroke_only_lit_shapes_are_refused_not_read_as_filled():
    # Inkscape's outline of a triangle (fill none, a 0.5 mm stroke) lights a band, not the
    # triangle: reading it as filled judged interfaces the mask does not have
    from maskgen.errors import UnmeasurableError
    from maskgen.render.svg import read_svg

    head = ('<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/'
            'namespaces/inkscape" width="20mm" height="20mm" viewBox="0 0 20 20"><g inkscape:label='
            '"sheet"><rect width="20" height="20" style="fill:none;stroke:#000;stroke-width:0.1"/></g>')
    tri = '<path d="M 10 10 L 20 5 L 20 15 Z" {}/>'

    def doc(layer_style, shape_style):
        return (head + f'<g inkscape:label="lit" {layer_style}>' + tri.format(shape_style)
                + "</g></svg>").encode()

    with pytest.raises(UnmeasurableError, match=r"could not measure: .*1 stroke-only shape\(s\) "
                                                r"\(fill none\).*Stroke to Path"):
        read_svg(doc('style="fill:none"', 'style="stroke:#000000;stroke-width:0.5"'))  # inherited
    with pytest.raises(UnmeasurableError, match="neither fill nor stroke"):
        read_svg(doc("", 'fill="none" stroke="none"'))
    for layer_style, shape_style in (("", ""), ('fill="none"', 'style="fill:#000"'),
                                     ("", 'fill="#000" stroke="#f00" stroke-width="0.3"')):
        sheet, lit, _ = read_svg(doc(layer_style, shape_style))  # a fill (SVG's default is black)
        assert lit.area == pytest.approx(0.5 * 10 * 10)
