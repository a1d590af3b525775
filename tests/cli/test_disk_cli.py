import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[2]


def test_issue_example_with_calibrate(run):
    assert run("calibrate", "material", ROOT / "templates/data/demo_material.csv", "--out", "cal.json",
               "--plot").exit_code == 0
    assert Path("cal.json").exists() and Path("cal-material.png").exists()
    assert run("calibrate", "projector", ROOT / "templates/data/demo_projector.csv", "--out", "cal.json").exit_code == 0
    cal = json.loads(Path("cal.json").read_text())
    res = run("disk", "sphere", "--radius", 10, "--curvature-radius", 7, "--calibration", "cal.json",
              "--out", "cap.png", "--dpi", 300, "--report", "--plot")
    assert res.exit_code == 0, res.output
    img = Image.open("cap.png")
    assert img.info["dpi"][0] == pytest.approx(300, abs=0.05)
    rep = json.loads(Path("cap.json").read_text())
    prof = rep["profile"]
    n = len(prof["R_mm"])
    assert all(len(prof[k]) == n for k in ("R_mm", "lambda_par", "intensity_mw_cm2", "grey"))
    assert rep["design"]["polar_angle_deg"] == pytest.approx(np.degrees(10.0 * 0 + rep["design"]["rho_max_mm"] / 7))
    assert rep["calibration_used"]["content"]["material"] == cal["material"] if "material" in cal else True
    assert Path("cap-plot.png").exists()


def test_calibrate_refuses_replacing_without_force(run):
    csv = ROOT / "templates/data/demo_material.csv"
    assert run("calibrate", "material", csv, "--out", "c.json").exit_code == 0
    res = run("calibrate", "material", csv, "--out", "c.json")
    assert res.exit_code == 2 and "--force" in res.stderr


def test_calibrate_bad_data_one_line(run):
    Path("bad.csv").write_text("intensity_mw_cm2,lambda_par\n0,1\n10,nan\n20,0.9\n30,0.8\n40,0.7\n")
    res = run("calibrate", "material", "bad.csv", "--out", "c.json")
    assert res.exit_code == 2 and len(res.stderr.strip().splitlines()) == 1
    assert not Path("c.json").exists()


@pytest.mark.parametrize("args,needle", [
    (["disk", "sphere", "--curvature-radius", "7"], "--calibration"),
    (["disk", "sphere", "--calibration", "demo"], "--curvature-radius"),
    (["disk", "cylinder", "--calibration", "demo"], "--hole"),
    (["disk", "cone", "--calibration", "demo"], "--sin-alpha"),
    (["disk", "cone", "--sin-alpha", "1.5", "--calibration", "demo"], "--sin-alpha=1.5"),
    (["disk", "sphere", "--radius", "30", "--curvature-radius", "7", "--calibration", "demo"], "radius=30 mm"),
    (["disk", "sphere", "--radius", "15", "--curvature-radius", "7", "--calibration", "demo"], "R in"),
    (["disk", "cylinder", "--hole", "2", "--radius", "10", "--calibration", "demo"], "--clip"),
    (["disk", "sphere", "--curvature-radius", "7", "--calibration", "nope.json"], "nope.json"),
    (["disk", "sphere", "--curvature-radius", "7", "--calibration", "demo", "--out", "x.svg"], ".png"),
])
def test_disk_bad_input(run, args, needle):
    res = run(*args)
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0]
    assert not Path("output").exists() and not Path("x.svg").exists()


def test_clip_writes_with_warning(run):
    res = run("disk", "cylinder", "--hole", "2", "--radius", "10", "--calibration", "demo", "--clip",
              "--dpi", 100, "--out", "c.png")
    assert res.exit_code == 0 and "warning" in res.stdout and Path("c.png").exists()


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "templates/disk").glob("*.toml")))
def test_fig5_templates_build(run, tmp_path, name):
    shutil.copytree(ROOT / "templates", tmp_path / "templates")
    res = run("build", tmp_path / "templates/disk" / f"{name}.toml", "--out", "o/", "--set", "dpi=100")
    assert res.exit_code == 0, res.output
    assert Path(f"o/{name}.png").exists() and Path(f"o/{name}.json").exists()


def test_profile_csv_and_dither(run):
    res = run("disk", "profile", ROOT / "templates/data/wavy_profile.csv", "--calibration", "demo",
              "--dither", "ordered", "--dpi", 200, "--out", "w.png")
    assert res.exit_code == 0, res.output
    assert Image.open("w.png").mode == "1"
