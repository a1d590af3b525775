"""The README's examples, run as a user would: in order, from an empty folder, with only
what the installed package ships (templates through ``maskgen templates``).

Every ``maskgen ...`` line of the README's code blocks and tour table runs through the
CLI in a temporary folder and must exit 0, and no example may overwrite a file an
earlier one wrote (the one exception: ``calibrate`` adding a part to a calibration
file, which is what the README says it does).  Lines whose comment says they need
*your* files (photos of the rig, a power-meter table) are not run; the test checks
that those are the only ones.
"""
from __future__ import annotations

import os
import re
import shlex
from pathlib import Path

from click.testing import CliRunner

from maskgen.cli.main import cli

README = Path(__file__).resolve().parents[1] / "README.md"
#: Files only a lab has; a README line that needs one must say so ("# your ...").
LAB_FILES = ("shot.png", "target.png", "power.csv", "dmd-power.csv")


def readme_commands() -> list[tuple[str, str]]:
    """``(command, comment)`` for every maskgen example, in the order of the README."""
    out, fenced = [], False
    for line in README.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fenced = not fenced
            continue
        found = ([line.strip()] if fenced else  # and the tour table's command cells
                 re.findall(r"`(maskgen [^`]+)`", line) if line.startswith("|") else [])
        for text in found:
            text = text.split("&&")[-1].strip()
            if not text.startswith("maskgen "):
                continue
            command, _, comment = text.partition(" #")
            out.append((command.strip(), comment.strip()))
    return out


def _state(folder: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(folder)): (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in folder.rglob("*") if p.is_file()}


def test_lab_data_lines_are_marked_and_nothing_else_is_skipped():
    commands = readme_commands()
    assert len(commands) >= 25
    for command, comment in commands:
        needs_lab = any(name in command.split() for name in LAB_FILES)
        assert needs_lab == comment.startswith("your"), (command, comment)


def test_readme_examples_run_in_order_from_an_empty_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    written: dict[str, str] = {}
    for command, comment in readme_commands():
        if comment.startswith("your"):
            continue
        before = _state(tmp_path)
        result = runner.invoke(cli, shlex.split(command)[1:], catch_exceptions=False)
        assert result.exit_code == 0, f"{command}\n{result.output}"
        after = _state(tmp_path)
        changed = sorted(k for k in before if after.get(k) != before[k])
        if changed and command.startswith("maskgen calibrate "):
            changed = [k for k in changed if not k.endswith(".json")]
        assert not changed, f"{command} rewrote {changed}, written by {[written[k] for k in changed]}"
        for key in after.keys() - before.keys():
            written[key] = command
    assert os.path.isfile("output/frames/manifest.json") and os.path.isfile("output/cap.json")


def test_code_map_names_every_package_and_module():
    text = README.read_text(encoding="utf-8")
    code_map = text[text.index("## Layout of the code"):]
    code_map = code_map[:code_map.index("\n## ", 1)]
    package = README.parent / "maskgen"
    names = [p.name + "/" for p in package.iterdir() if (p / "__init__.py").is_file()]
    names += [p.name for p in package.glob("*.py") if not p.name.startswith("_")]
    missing = sorted(n for n in names if f"{n}`" not in code_map)
    assert not missing, f"README 'Layout of the code' does not name maskgen/{missing}: add a row"
