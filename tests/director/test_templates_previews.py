"""Shipped director templates build from an empty folder; previews draw the line field."""
import json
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
