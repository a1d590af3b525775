"""``maskgen calibrate``: the calibration JSON and the --plot PNG are planned together
(paths, then sizes against the free space) before either is written."""
import os
import shutil
from pathlib import Path

import pytest

import maskgen.fileio

DATA = Path(__file__).resolve().parents[2] / "templates" / "data"
CASES = [("material", DATA / "demo_material.csv"), ("projector", DATA / "demo_projector.csv")]


@pytest.mark.parametrize("part, csv", CASES)
def test_a_plot_that_is_the_calibration_file_writes_nothing(run, tmp_path, part, csv):
    first = run("calibrate", part, csv, "--out", "cal.json")
    assert first.exit_code == 0, first.output
    before = (tmp_path / "cal.json").read_bytes()
    os.link(tmp_path / "cal.json", tmp_path / "same.png")  # one inode, two names
    result = run("calibrate", part, csv, "--out", "cal.json", "--plot", "same.png", "--force")
    assert result.exit_code == 2
    assert "same file" in result.output and "nothing was written" in result.output
    assert (tmp_path / "cal.json").read_bytes() == before


@pytest.mark.parametrize("part, csv", CASES)
def test_a_plot_that_cannot_be_written_stops_the_calibration_too(run, tmp_path, part, csv):
    (tmp_path / "plots").write_text("a file where a folder is named")
    result = run("calibrate", part, csv, "--out", "cal.json", "--plot", "plots/fit.png")
    assert result.exit_code == 2
    assert "plots is a file, not a folder" in result.output
    assert not (tmp_path / "cal.json").exists()


def test_both_files_are_summed_against_the_free_space_before_the_first_write(run, tmp_path,
                                                                              monkeypatch):
    part, csv = CASES[0]
    done = run("calibrate", part, csv, "--out", "a/cal.json", "--plot", "a/plot.png")
    assert done.exit_code == 0, done.output
    sizes = [(tmp_path / "a" / n).stat().st_size for n in ("cal.json", "plot.png")]
    # free space reported as one byte short of both files together, each fitting alone
    # (the operating system's answer is what is replaced: the planning is maskgen's)
    usage = shutil.disk_usage(tmp_path)
    monkeypatch.setattr(maskgen.fileio.shutil, "disk_usage",
                        lambda path: usage._replace(free=sum(sizes) - 1))
    assert max(sizes) < sum(sizes) - 1
    result = run("calibrate", part, csv, "--out", "b/cal.json", "--plot", "b/plot.png")
    assert result.exit_code == 2
    assert "2 file(s)" in result.output and "nothing was written" in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "b").exists()
    monkeypatch.setattr(maskgen.fileio.shutil, "disk_usage", lambda path: usage._replace(free=sum(sizes)))
    assert run("calibrate", part, csv, "--out", "b/cal.json", "--plot", "b/plot.png").exit_code == 0
