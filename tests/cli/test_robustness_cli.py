"""Issue 10's command-line cases: every allowed value answered, every bad one in one line."""
from __future__ import annotations

from pathlib import Path

import pytest


def error_line(res) -> str:
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("maskgen: error: ")
    return lines[0]


@pytest.mark.parametrize("args", [
    ["cone", "--nu", "1600"],
    ["cone", "--nu", "1000"],
    ["disk", "cone", "--lambda", "0.9", "--nu", "1600", "--calibration", "demo"],
])
def test_nu_beyond_the_physical_range(run, args):
    res = run(*args, "--out", "x.png")
    assert res.exit_code == 2
    line = error_line(res)
    assert "<= 10" in line or "[0, 10]" in line
    assert "physical range" in line and not Path("x.png").exists()


def test_nan_nu_says_not_finite(run):
    res = run("cone", "--nu", "nan", "--out", "x.svg")
    assert res.exit_code == 2
    line = error_line(res)
    assert "not a finite number" in line and "nu < 0" not in line


@pytest.mark.parametrize("pitch", ["1e-4", "1e-6", "1e-9"])
def test_bistrip_pitch_keeps_the_teeth_cap(run, pitch):
    # 1e-4 wrote 100,000 teeth in 63 s, 1e-6 grew past 5.5 GB, 1e-9 died in MemoryError
    res = run("bistrip", "--pitch", pitch, "--out", "b.svg")
    assert res.exit_code == 2
    line = error_line(res)
    assert "at most 10000 (pitch >= 0.001 mm)" in line and not Path("b.svg").exists()


def test_cone_at_20000_dpi_names_16933(run):
    # '16932 or lower' was advised where 16933 works
    res = run("cone", "--out", "c.png", "--dpi", 20000)
    assert res.exit_code == 2 and "use --dpi 16933 or lower" in res.stderr


def test_no_dpi_below_the_minimum_is_advised(run):
    res = run("disk", "sphere", "--radius", 100000, "--curvature-radius", 200000,
              "--calibration", "demo", "--out", "d.png", "--dpi", 100)
    assert res.exit_code == 2
    assert "--dpi <= 3" not in res.stderr
    assert "even the lowest 10 dpi exceeds it" in res.stderr and "smaller --radius" in res.stderr
    res = run("disk", "sphere", "--radius", 8000, "--curvature-radius", 20000,
              "--calibration", "demo", "--out", "d.png", "--dpi", 100)
    assert "use --dpi 31 or lower" in res.stderr


def test_non_monotone_calibrations_are_refused_or_carry_a_warning(run):
    Path("m.csv").write_text("intensity_mw_cm2,lambda_par\n0,0.99\n20,0.6\n40,0.95\n60,0.5\n"
                             "80,0.9\n100,0.5\n")
    Path("p.csv").write_text("grey,intensity_mw_cm2\n0,0.1\n50,20\n100,10\n150,60\n255,130\n")
    for kind, csv in (("material", "m.csv"), ("projector", "p.csv")):
        res = run("calibrate", kind, csv, "--out", f"{kind}.json")
        assert res.exit_code == 2 and "--allow-non-monotone" in error_line(res)
        assert not Path(f"{kind}.json").exists()
    res = run("calibrate", "material", "m.csv", "--out", "cal.json", "--allow-non-monotone")
    assert res.exit_code == 0 and "warning: non-monotone calibration accepted" in res.stdout
    assert "non-monotone" in Path("cal.json").read_text()


def test_a_design_repeats_its_calibrations_warning(run):
    import json

    Path("m.csv").write_text("intensity_mw_cm2,lambda_par\n0,0.99\n20,0.6\n40,0.95\n60,0.5\n"
                             "80,0.9\n100,0.5\n")
    assert run("calibrate", "material", "m.csv", "--out", "cal.json",
               "--allow-non-monotone").exit_code == 0
    res = run("disk", "sphere", "--radius", 5, "--curvature-radius", 12, "--calibration",
              "cal.json", "--dpi", 100, "--out", "d.png", "--report")
    assert res.exit_code == 0, res.output
    assert "warning: non-monotone calibration accepted" in res.stdout
    report = json.loads(Path("d.json").read_text())
    assert any(w.startswith("non-monotone calibration accepted") for w in report["warnings"])
