"""Progress of a mask rendering: the library's callback and the stderr lines past 2 s."""
from __future__ import annotations

from pathlib import Path

from maskgen.patterns import array
from maskgen.render import RenderOptions, render_outputs


def test_render_outputs_reports_each_file_and_the_png_bands(tmp_path):
    calls = []
    layout = array(lam_par=0.8, nx=2, ny=2, size=20.0)
    paths = [tmp_path / "a.svg", tmp_path / "a.png", tmp_path / "a.dxf"]
    out = render_outputs(layout, paths, RenderOptions(dpi=1200), report=tmp_path / "a.json",
                         progress=lambda stage, done, total: calls.append((stage, done, total)))
    assert [p for p, _, _ in out] == [*paths, tmp_path / "a.json"]
    fractions = [done / total for _, done, total in calls]
    assert fractions == sorted(fractions) and fractions[0] == 0 and fractions[-1] == 1
    stages = [s for s, _, _ in calls]
    assert stages.count("png a.png") > 4  # before, per band (1,181 rows: 5 bands), after
    assert {"svg a.svg", "dxf a.dxf", "report"} <= set(stages)
    png = [d for s, d, t in calls if s == "png a.png"]
    total = calls[-1][2]  # four steps: three files and the report
    assert min(png) * 4 == total and max(png) * 4 == 2 * total  # the second quarter


def test_a_fast_rendering_says_nothing_on_stderr(run):
    res = run("cone", "--out", "c.svg", "--out", "c.png", "--dpi", 200)
    assert res.exit_code == 0 and res.stderr == ""


def test_a_long_rendering_shows_progress_on_stderr(run, monkeypatch):
    from maskgen.cli import progress

    monkeypatch.setattr(progress, "MIN_S", 0.0)  # as if every rendering took over 2 s
    res = run("array", "--lambda", 0.8, "--out", "a.png", "--dpi", 600)
    assert res.exit_code == 0, res.output
    assert "rendering: png a.png" in res.stderr and "%" in res.stderr
    assert "rendering" not in res.stdout and Path("a.png").exists()


def test_a_long_build_says_so_on_stderr(run, monkeypatch):
    from maskgen.cli import progress

    monkeypatch.setattr(progress, "MIN_S", 0.01)  # a 60 x 60 array builds in ~0.3 s
    res = run("array", "--lambda", 0.8, "--nx", 60, "--ny", 60, "--size", 60, "--out", "a.svg")
    assert res.exit_code == 0, res.output
    assert "building the array layout (over 0.01 s) ..." in res.stderr
    assert "building" not in res.stdout
