"""``maskgen templates``, ``maskgen templates copy`` and ``maskgen build NAME``, run from an
empty folder (the fixture's temporary cwd): only the packaged templates are reachable."""
from __future__ import annotations

import json
from pathlib import Path

from maskgen.templates import TEMPLATE_ROOT, shipped_templates


def test_list_prints_one_line_per_template_and_data_file(run):
    res = run("templates")
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    entries = shipped_templates(data=True)
    assert len(lines) == len(entries)
    for line, t in zip(lines, entries):
        name, kind, description = line.split(None, 2)
        assert (name, kind, description) == (t.name, t.kind, t.description)


def test_copy_then_rerun_needs_force(run):
    res = run("templates", "copy", "snap")
    assert res.exit_code == 0, res.output
    assert res.output.splitlines() == ["wrote snap.toml", f"wrote {Path('data/blob.csv')}"]
    assert Path("snap.toml").read_bytes() == (TEMPLATE_ROOT / "snap.toml").read_bytes()
    again = run("templates", "copy", "snap")
    assert again.exit_code == 2
    assert again.output.strip() == "maskgen: error: snap.toml exists; pass --force to overwrite it"
    assert run("templates", "copy", "snap", "--force").exit_code == 0


def test_copy_unknown_name_is_one_line_naming_the_templates(run):
    res = run("templates", "copy", "pyramid")
    assert res.exit_code == 2
    assert len(res.output.strip().splitlines()) == 1
    assert "'pyramid' is not a shipped template" in res.output and "three-shapes" in res.output


def test_build_takes_a_shipped_template_by_name(run):
    res = run("build", "cone", "--out", "output/", "--dpi", 100, "--lambda", 0.85)
    assert res.exit_code == 0, res.output
    assert Path("output/cone.svg").exists() and Path("output/cone.png").exists()
    report = json.loads(Path("output/cone.json").read_text())
    assert report["material"]["lambda_par"] == 0.85


def test_build_a_copied_template_with_a_data_file(run):
    assert run("templates", "copy", "snap", "work").exit_code == 0
    res = run("build", "work/snap.toml", "--out", "output/snap.svg")
    assert res.exit_code == 0, res.output
    assert Path("output/snap.svg").exists()


def test_build_unknown_name_is_bad_input(run):
    res = run("build", "pyramid")
    assert res.exit_code == 2
    assert "'pyramid' is neither a template file nor a shipped template" in res.output
