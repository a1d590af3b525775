"""``maskgen check`` never passes a file it could not fully measure (issue 10, item 1)."""
from __future__ import annotations

from pathlib import Path

import ezdxf
import gdstk
import pytest

BOWTIE = '<path d="M 10,10 L 30,30 L 30,10 L 10,30 Z"/>'


def svg(lit: str, *, sheet: bool = True, defs: str = "") -> str:
    frame = '<g id="sheet"><path d="M 0,0 L 40,0 L 40,40 L 0,40 Z"/></g>' if sheet else ""
    return ('<?xml version="1.0"?>\n<svg xmlns="http://www.w3.org/2000/svg" '
            'xmlns:xlink="http://www.w3.org/1999/xlink" width="40mm" height="40mm" '
            f'viewBox="0 0 40 40"><defs>{defs}</defs>{frame}<g id="lit">{lit}</g></svg>')


def check(run, text: str, name: str = "m.svg"):
    Path(name).write_text(text)
    return run("check", name, "--lambda", 0.8)


def measure_error(res) -> str:
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("maskgen: error: could not measure: "), res.stderr
    assert "nan" not in res.stdout and "PASS" not in res.stdout
    return lines[0]


def test_bowtie_alone_fails(run):
    res = check(run, svg(BOWTIE))
    assert res.exit_code == 1 and "6 of 6 interface segments incompatible" in res.stdout


@pytest.mark.parametrize("triangle, sheet", [
    ("M 1e308,1e308 L 1.5e308,1e308 L 1e308,1.5e308 Z", True),   # exited 0 or 1 with nan
    ("M 1e300,1e300 L 2e300,1e300 L 1e300,2e300 Z", True),       # 300-digit offenders, nan
    ("M 1e300,1e300 L 2e300,1e300 L 1e300,2e300 Z", False),      # dropped the bow-tie's edges
    ("M -1e308,-1e308 L 1e308,-1e308 L 1e308,1e308 Z", False),   # swallowed the bow-tie
    ("M 1e6,1e6 L 1.5e6,1e6 L 1e6,1.5e6 Z", True),               # beyond 1e4 x the sheet
])
def test_far_coordinates_are_refused_not_judged(run, triangle, sheet):
    line = measure_error(check(run, svg(BOWTIE + f'<path d="{triangle}"/>', sheet=sheet)))
    assert "mm" in line and ("beyond" in line or "spans" in line)


def test_within_the_bound_every_lit_polygon_is_still_judged(run):
    alone = check(run, svg(BOWTIE))
    far = check(run, svg(BOWTIE + '<path d="M 1000,1000 L 1500,1000 L 1000,1500 Z"/>'))
    assert far.exit_code == 1
    bowtie_offenders = [ln for ln in alone.stdout.splitlines() if "OFFENDER" in ln]
    assert len(bowtie_offenders) == 6
    assert all(ln in far.stdout.splitlines() for ln in bowtie_offenders)


@pytest.mark.parametrize("lit, defs, needle", [
    ('<path d="M 10,10 L 30,30 L 30,10 L 10,30"/>', "", "open path"),       # passed: ignored
    ('<path d="M 10,10 L 30,30 L 30,10 L 10,1e999 Z"/>', "", "not a finite"),  # passed
    ('<use xlink:href="#b"/>' + BOWTIE, f'<path id="b" {BOWTIE[6:]}', "<use>"),
    ('<text x="5" y="5">lit</text>' + BOWTIE, "", "<text>"),
    (f'<path clip-path="url(#c)" {BOWTIE[6:]}', '<clipPath id="c"><rect width="1" height="1"/></clipPath>',
     "clipped"),
])
def test_svg_lit_content_that_is_not_read_is_refused(run, lit, defs, needle):
    assert needle in measure_error(check(run, svg(lit, defs=defs)))


def _dxf(path: Path, extra) -> None:
    doc = ezdxf.new("R12")
    msp = doc.modelspace()
    msp.add_polyline2d([(0, 0), (40, 0), (40, 40), (0, 40)], close=True, dxfattribs={"layer": "SHEET"})
    msp.add_polyline2d([(10, 10), (30, 30), (30, 10), (10, 30)], close=True, dxfattribs={"layer": "LIT"})
    extra(doc, msp)
    doc.saveas(path)


def _block(doc, msp):
    block = doc.blocks.new("B")
    block.add_polyline2d([(5, 5), (6, 5), (5, 6)], close=True, dxfattribs={"layer": "LIT"})
    msp.add_blockref("B", (0, 0))


@pytest.mark.parametrize("extra, needle", [
    (lambda doc, msp: msp.add_line((1, 1), (2, 3), dxfattribs={"layer": "LIT"}), "LINE (open)"),
    (lambda doc, msp: msp.add_text("x", dxfattribs={"layer": "LIT"}), "TEXT"),
    (_block, "INSERT"),
    (lambda doc, msp: msp.add_polyline2d([(1e6, 1e6), (2e6, 1e6), (1e6, 2e6)], close=True,
                                         dxfattribs={"layer": "LIT"}), "beyond"),
])
def test_dxf_lit_content_that_is_not_read_is_refused(run, extra, needle):
    _dxf(Path("m.dxf"), extra)
    res = run("check", "m.dxf", "--lambda", 0.8)
    assert needle in measure_error(res)


def test_dxf_bowtie_alone_fails(run):
    _dxf(Path("m.dxf"), lambda doc, msp: None)
    assert run("check", "m.dxf", "--lambda", 0.8).exit_code == 1


def _gds(path: Path, second_top: bool, far: bool = False) -> None:
    # user unit and database unit 1 mm: 32-bit coordinates reach 2e9 mm (with 1 nm they
    # stop at 2147 mm, inside the bound)
    lib = gdstk.Library(unit=1e-3, precision=1e-3)
    cell = lib.new_cell("MASK")
    cell.add(gdstk.Polygon([(0, 0), (40, 0), (40, 40), (0, 40)], layer=1))
    cell.add(gdstk.Polygon([(10, 10), (30, 30), (30, 10), (10, 30)], layer=2))
    if far:
        cell.add(gdstk.Polygon([(1e6, 1e6), (2e6, 1e6), (1e6, 2e6)], layer=2))
    if second_top:
        other = lib.new_cell("OTHER")
        other.add(gdstk.Polygon([(0, 0), (1, 0), (0, 1)], layer=2))
    lib.write_gds(str(path))


def test_gds_second_top_cell_with_lit_polygons_is_refused(run):
    _gds(Path("m.gds"), second_top=False)
    assert run("check", "m.gds", "--lambda", 0.8).exit_code == 1
    _gds(Path("two.gds"), second_top=True)
    assert "top cells" in measure_error(run("check", "two.gds", "--lambda", 0.8))
    _gds(Path("far.gds"), second_top=False, far=True)
    assert "beyond" in measure_error(run("check", "far.gds", "--lambda", 0.8))


def test_gds_read_error_is_one_line_without_the_gdstk_line(tmp_path):
    import subprocess
    import sys

    (tmp_path / "bad.gds").write_bytes(b"garbage")
    r = subprocess.run([sys.executable, "-m", "maskgen", "check", "bad.gds", "--lambda", "0.8"],
                       cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "[GDSTK]" not in r.stderr, r.stderr
    assert lines[0].startswith("maskgen: error: bad.gds: not a readable GDSII file (")


def test_bad_director_in_metadata_is_one_line(run):
    run("cone", "--lambda", 0.8, "--out", "m.svg")
    text = Path("m.svg").read_text().replace('"director_deg":0.0', '"director_deg":"north"')
    assert '"north"' in text
    Path("m.svg").write_text(text)
    res = run("check", "m.svg")
    assert res.exit_code == 2 and "director_deg='north'" in res.stderr
