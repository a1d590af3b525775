import json
import re
from pathlib import Path

import pytest

from maskgen import __version__
from maskgen.render import read_layout


def one_error_line(result):
    lines = [l for l in result.stderr.splitlines() if l.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("maskgen: error: ")
    return lines[0]


def test_main_job_writes_svg(run):
    res = run("cone", "--lambda", 0.9, "--out", "output/cone.svg")
    assert res.exit_code == 0, res.output
    assert Path("output/cone.svg").exists()
    sheet, lit, meta = read_layout("output/cone.svg")
    assert sheet.area == pytest.approx(400.0, rel=1e-9)
    assert "theta=" in res.stdout


def test_default_output_path(run):
    assert run("anticone", "--lambda", 0.8).exit_code == 0
    assert Path("output/anticone.svg").exists()


@pytest.mark.parametrize("ext", ["svg", "png", "dxf", "gds"])
def test_every_format_and_report(run, ext):
    res = run("array", "--lambda", 0.8, "--nx", 3, "--ny", 2, "--size", 30, "--dpi", 300,
              "--out", f"a.{ext}", "--report")
    assert res.exit_code == 0, res.output
    rep = json.loads(Path("a.json").read_text())
    assert rep["material"]["theta_deg"] == pytest.approx(50.19442890773481)
    assert len(rep["tips"]) == 6 + 8  # 6 cones; rays leave 10 x 15 mm cells through the sides: 8 kinks
    assert Path(f"a.{ext}").stat().st_size > 0


def test_multiple_outputs_and_bistrip_options(run):
    res = run("bistrip", "--lambda", 0.8, "--join", "straight", "--out", "s.svg", "--out", "s.dxf")
    assert res.exit_code == 0
    assert "INCOMPATIBLE" in res.stdout
    assert Path("s.svg").exists() and Path("s.dxf").exists()


def test_snap_points_and_csv(run, tmp_path):
    res = run("snap", "--lambda", 0.8, "--points", "0,0 10,0 10,8 0,8 0,0", "--tooth", 1,
              "--out", "p.svg")
    assert res.exit_code == 0, res.output
    assert "max_deviation_mm" in res.stdout
    Path("c.csv").write_text("x;y\n0;0\n10;0\n5;8\n0;0\n")
    assert run("snap", "--lambda", 0.8, "--input", "c.csv", "--out", "c.svg").exit_code == 0


def test_never_overwrite_without_force(run):
    assert run("cone", "--out", "c.svg").exit_code == 0
    before = Path("c.svg").read_bytes()
    res = run("cone", "--lambda", 0.7, "--out", "c.svg")
    assert res.exit_code == 2
    assert "--force" in one_error_line(res)
    assert Path("c.svg").read_bytes() == before
    assert run("cone", "--lambda", 0.7, "--out", "c.svg", "--force").exit_code == 0
    assert Path("c.svg").read_bytes() != before


def test_existing_second_output_blocks_all(run):
    Path("b.png").write_bytes(b"keep")
    res = run("cone", "--out", "a.svg", "--out", "b.png")
    assert res.exit_code == 2
    assert not Path("a.svg").exists() and Path("b.png").read_bytes() == b"keep"


@pytest.mark.parametrize("args,needle", [
    (["cone", "--lambda", "-0.5"], "--lambda=-0.5"),
    (["cone", "--lambda", "0"], "--lambda=0"),
    (["cone", "--lambda", "nan"], "--lambda=nan"),
    (["cone", "--nu", "-1"], "--nu=-1"),
    (["cone", "--nu", "0"], "--nu=0"),
    (["cone", "--size", "-3"], "--size=-3"),
    (["cone", "--width", "0"], "--width=0"),
    (["array", "--nx", "0"], "--nx=0"),
    (["array", "--ny", "1000"], "--ny=1000"),
    (["bistrip", "--teeth", "0"], "--teeth=0"),
    (["bistrip", "--pitch", "-1"], "--pitch=-1"),
    (["bistrip", "--join", "wavy"], "wavy"),
    (["snap", "--points", "0,0"], "points"),
    (["snap", "--points", "a,b c,d"], "points"),
    (["snap", "--points", "0,0 1,1", "--tooth", "0"], "--tooth=0"),
    (["snap"], "--points"),
    (["cone", "--out", "x.pdf"], ".pdf"),
    (["cone", "--dpi", "0", "--out", "x.png"], "--dpi=0"),
    (["cone", "--margin", "-1"], "--margin=-1"),
    (["cone", "--lambda", "abc"], "abc"),
])
def test_bad_input_one_line_no_file(run, args, needle):
    res = run(*args, "--out", "bad.svg") if "--out" not in args else run(*args)
    assert res.exit_code == 2, res.output
    line = one_error_line(res)
    assert needle in line
    assert not any(Path(".").glob("bad.*")) and not any(Path(".").glob("x.*"))
    assert not Path("output").exists()


def test_help_and_version(run):
    res = run("--version")
    assert res.exit_code == 0 and __version__ in res.stdout
    for cmd in ("cone", "anticone", "array", "bistrip", "snap", "check", "build"):
        res = run(cmd, "--help")
        assert res.exit_code == 0
        assert "Example" in res.stdout and "maskgen " + cmd in res.stdout
    assert "mm" in run("cone", "--help").stdout


def test_no_temporary_files_left(run):
    assert run("cone", "--out", "c.png", "--dpi", 200).exit_code == 0
    assert sorted(p.name for p in Path(".").iterdir()) == ["c.png"]
