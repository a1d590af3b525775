import json
import shutil
from pathlib import Path

import pytest

TEMPLATES = Path(__file__).resolve().parents[2] / "templates"


@pytest.fixture
def templates(tmp_path):
    dest = tmp_path / "templates"
    shutil.copytree(TEMPLATES, dest)
    return dest


@pytest.mark.parametrize("name", ["cone", "anticone", "array", "bistrip", "snap"])
def test_every_template_builds(run, templates, name):
    res = run("build", templates / f"{name}.toml", "--out", "output/", "--dpi", 150)
    assert res.exit_code == 0, res.output
    assert Path(f"output/{name}.svg").exists() and Path(f"output/{name}.png").exists()
    rep = json.loads(Path(f"output/{name}.json").read_text())
    assert rep["params"] if "params" in rep else rep


def test_command_line_overrides_template(run, templates):
    assert run("build", templates / "cone.toml", "--out", "o/", "--lambda", 0.7, "--dpi", 100).exit_code == 0
    rep = json.loads(Path("o/cone.json").read_text())
    assert rep["material"]["lambda_par"] == 0.7


def test_template_every_key_commented_with_unit(templates):
    for path in templates.glob("*.toml"):
        for line in path.read_text().splitlines():
            if "=" in line and not line.lstrip().startswith(("#", "[")):
                assert "#" in line, f"{path.name}: {line!r} has no comment"


def test_unknown_template_key_is_error(run, tmp_path):
    t = tmp_path / "bad.toml"
    t.write_text('pattern = "cone"\nlambda = 0.8\nsise = 20\n')
    res = run("build", t)
    assert res.exit_code == 2 and "sise" in res.stderr
    t.write_text('pattern = "cone"\n[output]\nformat = ["svg"]\n')
    res = run("build", t)
    assert res.exit_code == 2 and "format" in res.stderr
    t.write_text('pattern = "cone"\n')
    res = run("build", t, "--nx", 3)
    assert res.exit_code == 2 and "--nx" in res.stderr


def test_bad_template_value(run, tmp_path):
    t = tmp_path / "bad.toml"
    t.write_text('pattern = "cone"\nlambda = -1\n')
    res = run("build", t, "--out", "o/")
    assert res.exit_code == 2 and "lambda_par=-1" in res.stderr
    assert not Path("o").exists()


def test_errors_name_flags_from_the_command_line_and_keys_from_the_template(run, tmp_path):
    t = tmp_path / "t.toml"
    t.write_text('pattern = "cone"\nlambda = 0.8\n')
    res = run("build", t, "--out", "o/", "--lambda", -1)
    assert res.exit_code == 2 and "--lambda=-1" in res.stderr
    t.write_text('pattern = "cone"\nlambda = 0.8\nsize = -4\n')
    res = run("build", t, "--out", "o/")
    assert res.exit_code == 2 and "size=-4" in res.stderr and "--size" not in res.stderr
    assert not Path("o").exists()


def test_a_sequence_is_sent_to_frames(run, templates):
    res = run("build", templates / "sequences" / "three-shapes.toml")
    assert res.exit_code == 2 and "maskgen frames" in res.stderr and "pattern=None" not in res.stderr
