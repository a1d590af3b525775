"""``--out NAME.html`` wherever designs are written: patterns, build, disk, relax."""
from __future__ import annotations

import pytest
from click.testing import CliRunner

from maskgen.cli.main import cli


@pytest.fixture
def run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    return lambda *args: runner.invoke(cli, [str(a) for a in args], catch_exceptions=False)


def test_pattern_html_written_and_not_overwritten(run, tmp_path):
    result = run("cone", "--lambda", "0.8", "--size", "20", "--out", "c.html", "--out", "c.svg")
    assert result.exit_code == 0, result.output
    assert "wrote c.html (html)" in result.output
    page = (tmp_path / "c.html").read_bytes()
    assert page.startswith(b"<!DOCTYPE html>") and b'id="view3d"' in page and b"maskgen cone" in page
    again = run("cone", "--lambda", "0.7", "--out", "c.html")
    assert again.exit_code == 2
    assert (tmp_path / "c.html").read_bytes() == page


def test_build_template_to_html(run, tmp_path):
    (tmp_path / "t.toml").write_text('pattern = "cone"\nlambda = 0.8\nsize = 20.0\n', encoding="utf-8")
    result = run("build", "t.toml", "--out", "t.html")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "t.html").read_bytes().startswith(b"<!DOCTYPE html>")


def test_disk_html_beside_the_png(run, tmp_path):
    result = run("disk", "sphere", "--radius", "10", "--curvature-radius", "7", "--calibration", "demo",
                 "--dpi", "200", "--out", "s.png", "--out", "s.html")
    assert result.exit_code == 0, result.output
    assert "wrote s.html (design report)" in result.output
    page = (tmp_path / "s.html").read_text(encoding="utf-8")
    printed = [line.split("warning: ", 1)[1] for line in result.output.splitlines() if "warning: " in line]
    assert printed and all(w.replace("'", "&#x27;") in page for w in printed)
    assert "maskgen disk sphere" in page and "intensity map" in page


def test_disk_refuses_other_extensions(run):
    result = run("disk", "sphere", "--curvature-radius", "7", "--calibration", "demo", "--out", "s.txt")
    assert result.exit_code == 2
    assert ".html" in result.output


def test_relax_html_has_the_relaxers_figures(run, tmp_path):
    result = run("relax", "--quality", "draft", "--out", "r.html", "cone", "--lambda", "0.8", "--size", "20")
    assert result.exit_code == 0, result.output
    page = (tmp_path / "r.html").read_text(encoding="utf-8")
    assert "Measured against theory" in page and "convergence" in page
    assert "started from the pyramid isometry" in page


def test_relax_model_line_says_isometry_once(run, tmp_path):
    result = run("relax", "--model", "isometry", "--quality", "draft", "--out", "d.html", "--report",
                 "disk", "sphere", "--radius", "10", "--curvature-radius", "7")
    assert result.exit_code == 0, result.output
    page = (tmp_path / "d.html").read_text(encoding="utf-8")
    assert "exact forward isometry, no relaxation" in page
    assert "isometry isometry" not in page
    assert "isometry isometry" not in (tmp_path / "d.json").read_text(encoding="utf-8")


def test_frames_html(run, tmp_path):
    (tmp_path / "t.toml").write_text('pattern = "cone"\nlambda = 0.8\nsize = 20.0\n', encoding="utf-8")
    result = run("frames", "t.toml", "--device", "lcr4500", "--exposure", "60", "--out", "fr", "--html", "fr.html")
    assert result.exit_code == 0, result.output
    assert "wrote fr.html (design report)" in result.output
    page = (tmp_path / "fr.html").read_text(encoding="utf-8")
    assert 'id="frames"' in page and 'id="view3d"' in page and "delivered intensity" in page
    assert "lcr4500" in page.lower() or "LightCrafter 4500" in page
    again = run("frames", "t.toml", "--device", "lcr4500", "--exposure", "60", "--out", "fr2", "--html", "fr.html")
    assert again.exit_code == 2 and not (tmp_path / "fr2").exists()
    wrong = run("frames", "t.toml", "--device", "lcr4500", "--exposure", "60", "--out", "fr3", "--html", "fr.txt")
    assert wrong.exit_code == 2 and ".html" in wrong.output


def test_frames_html_of_a_grey_disk_shows_its_forward_shape(run, tmp_path):
    (tmp_path / "cap.toml").write_text('pattern = "disk"\ntarget = "sphere"\nradius = 10.0\n'
                                       'curvature_radius = 7.0\ncalibration = "demo"\n', encoding="utf-8")
    result = run("frames", "cap.toml", "--device", "lcr4500", "--exposure", "30", "--out", "fr", "--html", "cap.html")
    assert result.exit_code == 0, result.output
    page = (tmp_path / "cap.html").read_text(encoding="utf-8")
    assert "forward isometry of the requested intensity through the material curve" in page
    # the shape the frames ask for is the design's: a 7 mm cap on a 10 mm sheet, 6.58 mm high
    assert "extent 14 × 14 × 6.58 mm" in page
