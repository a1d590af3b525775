"""The spiral-sector pattern: compatible arms, its curvature by two routes, all formats."""
import json
import math

import pytest
from click.testing import CliRunner

from maskgen.check import check_layout
from maskgen.cli.main import cli
from maskgen.director.curvature import lit_disk_deficit
from maskgen.director import parse_director
from maskgen.errors import PatternError
from maskgen.material import Material
from maskgen.patterns.spiral import spiral


@pytest.mark.parametrize("kw", [dict(), dict(arms=7, lit_fraction=0.3, lam_par=0.6, nu=1.0, core=3.0),
                                dict(arms=1, lit_fraction=0.9, lam_par=0.95)])
def test_angle_sums_add_up_to_the_closed_form(kw):
    # vertices (angle sums) + edges (geodesic-curvature jumps) against Gauss-Bonnet on
    # a circle: 2 pi F (1 - lam_par/lam_perp)
    layout = spiral(**kw)
    p = layout.predictions
    assert math.isclose(p["centre_curvature_angle_sums_rad"], p["centre_curvature_closed_form_rad"],
                        rel_tol=1e-12)
    assert math.isclose(p["leading_edge_curvature_rad"], -p["trailing_edge_curvature_rad"], rel_tol=1e-12)
    assert len(layout.tips) == 2 * layout.params["arms"]


def test_every_interface_is_compatible_and_the_radial_variant_is_not():
    layout = spiral(radius=5.0, arms=3)
    result = check_layout(layout)
    assert result.success and result.n_segments > 100
    assert result.max_angle_error_deg < 0.01 and result.max_mismatch < 1e-4
    radial = spiral(radius=5.0, arms=3, edges="radial")
    bad = check_layout(radial)
    assert not bad.success and bad.n_offenders == bad.n_segments
    assert not radial.compatible and "INCOMPATIBLE" in radial.notes[0]


def test_lit_disk_deficits():
    m = Material(0.8)
    # azimuthal: the uniform-lambda cone of docs/physics.md §4 (sin alpha = lam_par/lam_perp)
    assert math.isclose(lit_disk_deficit(parse_director("azimuthal"), m),
                        2 * math.pi * (1 - m.lam_par / m.lam_perp), rel_tol=1e-14)
    assert lit_disk_deficit(parse_director("radial"), m) < 0  # an anti-cone
    # the spiral whose circles are compatible (tangent at theta to the director)
    anchored = parse_director(f"spiral:{90 - m.theta_deg}")
    assert math.isclose(lit_disk_deficit(anchored, m), 2 * math.pi * (1 - 1 / (m.lam_par * m.lam_perp)),
                        rel_tol=1e-12)


def test_errors_name_the_value():
    with pytest.raises(PatternError, match=r"lit_fraction=1\.5 must be in \(0, 1\)"):
        spiral(lit_fraction=1.5)
    with pytest.raises(PatternError, match="core=20"):
        spiral(core=20.0, radius=10.0)
    with pytest.raises(PatternError, match="theta"):
        spiral(nu=0.0)


def test_cli_renders_every_format_and_each_passes_check(tmp_path):
    runner = CliRunner()
    outs = [tmp_path / f"s.{ext}" for ext in ("svg", "dxf", "gds", "png")]
    args = ["spiral", "--arms", "3", "--lit-fraction", "0.5", "--radius", "5",
            *sum((["--out", str(p)] for p in outs), []), "--report", str(tmp_path / "s.json")]
    r = runner.invoke(cli, args)
    assert r.exit_code == 0, r.output
    assert all(p.stat().st_size > 0 for p in outs)
    report = json.loads((tmp_path / "s.json").read_text())
    assert report["director"]["kind"] == "azimuthal" and report["director"]["defects"]
    assert math.isclose(report["predictions"]["centre_curvature_rad"],
                        report["predictions"]["centre_curvature_closed_form_rad"], rel_tol=1e-12)
    for p in outs[:3]:
        r = runner.invoke(cli, ["check", str(p)])
        assert r.exit_code == 0, r.output
        assert "director azimuthal" in r.output and "PASS" in r.output
        # the monodomain reading of the same file fails
        assert runner.invoke(cli, ["check", str(p), "--director", "x"]).exit_code == 1
    r = runner.invoke(cli, ["spiral", "--lit-fraction", "2", "--out", str(tmp_path / "x.svg")])
    assert r.exit_code == 2 and "--lit-fraction" in r.output


def test_edge_chords_and_tips_add_up_to_the_closed_form():
    # a third route: the curvature each polygon chord carries (geodesic-curvature jump,
    # by its midpoint radius) plus the tips, summed over the whole disk
    from maskgen.director.curvature import curvature_within

    for kw in (dict(arms=2, radius=5.0), dict(arms=5, lit_fraction=0.3, radius=5.0, lam_par=0.6)):
        layout = spiral(**kw)
        total = curvature_within(layout, (0.0, 0.0), 0.999 * layout.params["radius_mm"])
        assert math.isclose(total, layout.predictions["centre_curvature_closed_form_rad"], rel_tol=1e-4)


@pytest.mark.parametrize("arms", [1, 2])
@pytest.mark.parametrize("fmt", ["svg", "dxf", "gds"])
def test_written_spiral_passes_check_with_the_layouts_segments(tmp_path, fmt, arms):
    # issue 12: GDSII cuts the one big lit polygon of 1 or 2 arms (> 199 points) and
    # puts a vertex, rounded to 1 nm, on a rim chord; the checker took the two halves
    # for interfaces and the joined chord (tangent to the director) for an offender
    import gdstk
    from maskgen.api import check_file, render_layout

    layout = spiral(arms=arms, lit_fraction=0.8, radius=3.0)
    path = tmp_path / f"s.{fmt}"
    path.write_bytes(render_layout(layout, fmt))
    if fmt == "gds":  # the file really is cut: more lit pieces than arms
        lit = [p for p in gdstk.read_gds(str(path)).top_level()[0].polygons if p.layer == 2]
        assert len(lit) > arms and max(len(p.points) for p in lit) <= 199
    result = check_file(path)
    assert result.success, result.offenders()[:2]
    assert result.n_segments == check_layout(layout).n_segments
