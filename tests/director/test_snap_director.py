"""snap --director: zig-zags of traced compatible curves on a patterned director."""
import math

import numpy as np
import pytest
from click.testing import CliRunner

from maskgen.check import check_layout
from maskgen.cli.main import cli
from maskgen.errors import PatternError
from maskgen.patterns.snap import snap

RING = np.column_stack([5 + 1.5 * np.cos(np.linspace(0, 2 * np.pi, 13)),
                        1.5 * np.sin(np.linspace(0, 2 * np.pi, 13))])


@pytest.fixture(scope="module")
def ring_layout():
    return snap(RING, lam_par=0.8, tooth=0.5, director="azimuthal", sheet_bounds=(-8, -8, 8, 8))


def test_snapped_ring_is_compatible_with_the_local_director(ring_layout):
    result = check_layout(ring_layout)
    assert result.success and result.max_mismatch < 1e-4
    assert ring_layout.director.kind == "azimuthal"
    assert 0 < ring_layout.predictions["max_deviation_mm"] < 0.5
    # the same ring judged against the monodomain is not compatible
    from maskgen.check import check_geometry

    assert not check_geometry(ring_layout.lit, ring_layout.sheet, ring_layout.material).success


def test_joints_carry_half_the_local_cone_deficit(ring_layout):
    # each joint turns between the two families at +-theta to the local director: in
    # its own frame it is a monodomain zig-zag tip, +-Omega/2 (docs/physics.md §3.5)
    half = ring_layout.material.cone_deficit_rad / 2
    angles = np.array([t.angle_rad for t in ring_layout.tips])
    assert len(angles) >= 20
    np.testing.assert_allclose(np.abs(angles), half, rtol=1e-9)
    assert abs(angles.sum()) < 1e-9 * len(angles)


def test_uniform_director_path_matches_the_monodomain_angle():
    line = np.array([[-6.0, -3.0], [6.0, 3.0]])
    lay = snap(line, lam_par=0.8, tooth=1.0, director="uniform:30", sheet_bounds=(-5, -5, 5, 5))
    result = check_layout(lay)
    assert result.success and result.max_angle_error_deg < 1e-9


def test_a_curve_through_the_defect_is_refused():
    with pytest.raises(PatternError, match="defect"):
        snap(np.array([[-2.0, 0.1], [2.0, 0.1]]), lam_par=0.8, tooth=0.5, director="azimuthal",
             sheet_bounds=(-3, -3, 3, 3))


def test_cli_snap_director_to_files_that_pass_check(tmp_path):
    points = " ".join(f"{x:.5f},{y:.5f}" for x, y in RING[:-1])
    runner = CliRunner()
    outs = [tmp_path / f"a.{e}" for e in ("svg", "gds", "dxf", "png")]
    r = runner.invoke(cli, ["snap", "--director", "azimuthal", "--points", points, "--closed",
                            "--sheet=-8,-8,8,8", "--tooth", "0.5", "--lambda", "0.8",
                            *sum((["--out", str(p)] for p in outs), [])])
    assert r.exit_code == 0, r.output
    assert "max_deviation_mm" in r.output
    assert all(p.stat().st_size > 0 for p in outs)
    for p in outs[:3]:  # the formats check reads back
        r = runner.invoke(cli, ["check", str(p)])
        assert r.exit_code == 0 and "director azimuthal" in r.output, r.output
    r = runner.invoke(cli, ["snap", "--director", "spiral:x", "--points", points])
    assert r.exit_code == 2 and "spiral:x" in r.output


def test_open_cut_is_compatible_where_the_sheet_clips_it():
    # a cut across a sheet off the defect: the legs that leave the sheet get a vertex on
    # the traced curve at the edge, so clipping leaves no chord piece (those would be
    # off by half the chord's turn)
    lay = snap(np.array([[6.0, -4.5], [6.0, 4.5]]), lam_par=0.8, tooth=2.0, director="azimuthal",
               sheet_bounds=(2, -4, 10, 4), lit_side="right")
    result = check_layout(lay)
    assert result.success and result.max_angle_error_deg < 0.02
    assert lay.predictions["max_deviation_mm"] < 0.4 * 2.0  # straddles the cut
    signs = [t.sign for t in sorted(lay.tips, key=lambda t: t.y_mm)]
    assert len(signs) >= 5 and all(a != b for a, b in zip(signs, signs[1:]))


def test_snap_and_check_on_a_printed_grid(tmp_path):
    # the azimuthal field exported as a CSV grid (the printed-director workflow): the cut
    # snapped on the grid is compatible with the grid and with the field it samples
    import math

    from maskgen.check import check_geometry
    from maskgen.director import parse_director

    path = tmp_path / "director.csv"
    xs, ys = np.arange(3.5, 8.51, 0.5), np.arange(-2.5, 2.51, 0.5)
    path.write_text("x_mm,y_mm,angle_deg\n" + "".join(
        f"{x:g},{y:g},{math.degrees(math.atan2(y, x)) + 90:.10f}\n" for y in ys for x in xs))
    lay = snap(np.array([[6.0, -2.0], [6.0, 2.0]]), lam_par=0.8, tooth=1.5, director=str(path),
               sheet_bounds=(4.0, -1.5, 8.0, 1.5), lit_side="right")
    assert lay.director.kind == "grid" and check_layout(lay).success
    exact = check_geometry(lay.lit, lay.sheet, lay.material, director=parse_director("azimuthal"))
    assert exact.success and exact.max_angle_error_deg < 0.01
    svg = tmp_path / "cut.svg"
    svg.write_bytes(__import__("maskgen").render_layout(lay, "svg"))
    r = CliRunner().invoke(cli, ["check", str(svg), "--director", str(path)])
    assert r.exit_code == 0 and "PASS" in r.output, r.output
    # a grid that does not reach the sheet's corners is refused, not extrapolated
    small = tmp_path / "small.csv"
    small.write_text("".join(f"{x},{y},90\n" for y in (0, 1) for x in (5, 6)))
    r = CliRunner().invoke(cli, ["check", str(svg), "--director", str(small)])
    assert r.exit_code == 2 and "does not cover" in r.output


def test_every_leg_of_a_tooth_is_compatible_and_lands_on_its_station():
    from maskgen.director import lit_length_mismatch, parse_director
    from maskgen.material import Material
    from maskgen.patterns.snap_director import _tooth

    field, material = parse_director("azimuthal"), Material(0.8)
    p, t = np.array([3.0, 1.7]), np.array([2.5, 0.85])  # a long tooth: Newton needs Broyden
    legs = _tooth(field, material, p, t, 1e-3, 0.05, True)
    assert len(legs) == 2 and {leg.family for leg in legs} == {1, -1}
    np.testing.assert_allclose(legs[0].points[0], p, atol=0)
    assert np.hypot(*(legs[-1].end - t)) <= 1e-10 * np.hypot(*(t - p))
    for leg in legs:
        assert lit_length_mismatch(field, material, leg).max() <= 1e-9
