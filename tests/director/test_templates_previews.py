"""Shipped director templates build from an empty folder; previews draw the line field."""
import json

import numpy as np
from pathlib import Path

import pytest
from click.testing import CliRunner

from maskgen.cli.main import cli
from maskgen.patterns.spiral import spiral
import maskgen
from maskgen.render.options import RenderOptions
from maskgen.report.design import mask_picture
from maskgen.render.director_lines import line_field_segments


@pytest.mark.parametrize("name", ["spiral", "snap-azimuthal"])
def test_template_builds_from_an_empty_folder_and_passes_check(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    r = runner.invoke(cli, ["build", name, "--out", "output/", "--dpi", "100"])
    assert r.exit_code == 0, r.output
    report = json.loads(Path(f"output/{name}.json").read_text())
    assert report["director"]["kind"] == "azimuthal"
    r = runner.invoke(cli, ["check", f"output/{name}.svg"])
    assert r.exit_code == 0 and "PASS" in r.output, r.output


def test_line_field_on_the_html_preview_only():
    lay = spiral(arms=2, radius=4.0, chord=0.1, rim_vertices=64)
    segs = line_field_segments(lay.director, lay.sheet)
    assert len(segs) > 100
    # ticks run along the director: perpendicular to the radius for the azimuthal field
    mid, d = segs.mean(axis=1), segs[:, 1] - segs[:, 0]
    assert abs((mid * d).sum(axis=1)).max() < 1e-12
    assert b'id="director-field"' not in maskgen.render_layout(lay, "svg")  # never on a mask
    picture = mask_picture(lay, RenderOptions(), {})  # the HTML report's mask preview
    assert 'id="director-field"' in picture.svg and "azimuthal director" in picture.caption


def test_shape_preview_plan_view_carries_the_deformed_line_field():
    from maskgen.render.shape_preview import _director_ticks

    lay = spiral(arms=2, radius=4.0, chord=0.1, rim_vertices=64)
    from maskgen.relax.mesh import mesh_polygon

    mesh = mesh_polygon(lay.sheet, size=1.0)  # the ticks need faces over the sheet, not its interfaces
    flat = np.column_stack([mesh.points, np.zeros(len(mesh.points))])
    ticks = _director_ticks(flat, mesh.faces, mesh.points, lay.director)
    # undeformed: the ticks are the reference line field over the sheet
    np.testing.assert_allclose(ticks, line_field_segments(lay.director, lay.sheet), atol=1e-12)
    assert len(ticks) > 50
    # a uniform stretch by 2 along x doubles every tick's x extent
    stretched = flat * np.array([2.0, 1.0, 1.0])
    moved = _director_ticks(stretched, mesh.faces, mesh.points, lay.director)
    np.testing.assert_allclose(np.diff(moved, axis=1)[:, 0, 0], 2 * np.diff(ticks, axis=1)[:, 0, 0], atol=1e-12)
    np.testing.assert_allclose(np.diff(moved, axis=1)[:, 0, 1], np.diff(ticks, axis=1)[:, 0, 1], atol=1e-12)
