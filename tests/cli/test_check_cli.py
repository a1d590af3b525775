import math
from pathlib import Path

import pytest

from maskgen.material import Material


@pytest.mark.parametrize("cmd", [["cone"], ["anticone"], ["array", "--nx", "3", "--ny", "2"],
                                 ["bistrip"], ["snap", "--points", "0,0 10,0 10,8 0,8 0,0"]])
@pytest.mark.parametrize("ext", ["svg", "dxf", "gds"])
def test_check_passes_library_patterns(run, cmd, ext):
    assert run(*cmd, "--lambda", 0.8, "--out", f"m.{ext}").exit_code == 0
    res = run("check", f"m.{ext}", "--lambda", 0.8)
    assert res.exit_code == 0, res.output
    assert "PASS" in res.stdout


def test_check_fails_straight_join(run):
    run("bistrip", "--lambda", 0.8, "--join", "straight", "--out", "s.svg")
    res = run("check", "s.svg", "--lambda", 0.8)
    assert res.exit_code == 1
    assert "OFFENDER" in res.stdout and "FAIL" in res.stdout


def test_check_reads_lambda_from_metadata_and_mirror(run):
    run("cone", "--lambda", 0.7, "--mirror", "--out", "m.svg")
    assert run("check", "m.svg").exit_code == 0
    assert run("check", "m.svg", "--lambda", 0.9).exit_code == 1  # snapped for 0.7


def hand_svg(theta_deg, l=10.0):
    t = math.tan(math.radians(theta_deg))
    a = l / t
    return f"""<?xml version="1.0"?>
<svg xmlns="http://www.w3.org/2000/svg" width="20mm" height="20mm" viewBox="0 0 20 20">
  <g id="sheet"><rect x="0" y="0" width="20" height="20" fill="none" stroke="black"/></g>
  <g id="lit">
    <path d="M 10 10 L {10 + a} 0 L {10 - a} 0 Z"/>
    <path d="M 10 10 L {10 - a} 20 L {10 + a} 20 Z"/>
  </g>
</svg>"""


def test_check_hand_made_mask(run):
    theta = Material(0.8).theta_deg
    Path("good.svg").write_text(hand_svg(theta))
    Path("bad.svg").write_text(hand_svg(theta + 5))
    assert run("check", "good.svg", "--lambda", 0.8).exit_code == 0
    res = run("check", "bad.svg", "--lambda", 0.8)
    assert res.exit_code == 1
    assert res.stdout.count("OFFENDER") == 4


def test_check_needs_lambda_without_metadata(run):
    Path("good.svg").write_text(hand_svg(50))
    res = run("check", "good.svg")
    assert res.exit_code == 2 and "--lambda" in res.stderr


def test_check_missing_file(run):
    res = run("check", "nope.svg", "--lambda", 0.8)
    assert res.exit_code == 2 and "nope.svg" in res.stderr
