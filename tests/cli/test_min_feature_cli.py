"""--min-feature on the pattern commands and build: relieved masks, the report, bad values."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from maskgen.render import read_layout


def test_pattern_command_relieves_and_reports(run):
    res = run("array", "--lambda", 0.8, "--nx", 2, "--ny", 2, "--size", 20, "--min-feature", 10,
              "--out", "a.dxf", "--report")
    assert res.exit_code == 0, res.output
    assert "min feature 10 um: 4 point contact(s) split" in res.stdout
    report = json.loads(Path("a.json").read_text())
    assert report["options"]["min_feature_um"] == 10
    assert [t["tips_after"] for t in report["relief"]["tips"] if t["omega_before_deg"] > 0] == [2] * 4
    assert max(abs(t["change_deg"]) for t in report["relief"]["tips"]) < 1e-9
    _, lit, meta = read_layout("a.dxf")
    assert len(lit.geoms) == 2  # one per column: the necks join the wedges that touched (6)
    assert meta["render_options"]["min_feature_um"] == 10


def test_build_takes_it_from_the_command_line_and_the_template(run):
    Path("t.toml").write_text('pattern = "cone"\nlambda = 0.8\n[output]\nformats = ["svg"]\n'
                              "min_feature = 5\nreport = true\n")
    assert run("build", "t.toml", "--out", "one/").exit_code == 0
    assert json.loads(Path("one/t.json").read_text())["relief"]["min_feature_um"] == 5
    assert run("build", "t.toml", "--out", "two/", "--min-feature", 20).exit_code == 0
    assert json.loads(Path("two/t.json").read_text())["relief"]["min_feature_um"] == 20


@pytest.mark.parametrize("value", ["0", "-3", "1e9", "nan"])
def test_bad_min_feature_is_one_line(run, value):
    res = run("cone", "--min-feature", value, "--out", "c.svg")
    assert res.exit_code == 2
    lines = [line for line in res.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "min-feature" in lines[0] and "(0, 1000]" in lines[0]
    assert not Path("c.svg").exists()


def test_too_large_for_the_cells_is_one_line(run):
    res = run("array", "--lambda", 0.8, "--size", 2, "--nx", 20, "--ny", 20,
              "--min-feature", 100, "--out", "a.svg")
    assert res.exit_code == 2
    assert "too large for these cells" in res.stderr and not Path("a.svg").exists()
