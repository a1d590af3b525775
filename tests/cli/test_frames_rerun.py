"""Reruns of 'maskgen frames --force' remove the previous run's frames and nothing else."""
import hashlib
import json
import os
from pathlib import Path

import pytest

from maskgen.cli.rerun import previous_frames, remove_frames
from tests.cli.test_frames_cli import CONE, ROOT, check_manifest
from tests.cli.test_projector_cli import write_profile


def sequence(path: Path, steps: int) -> Path:
    """A sequence of ``steps`` small dithered designs on a 1-bit device (one image per step)."""
    designs = [(CONE, -6.0), (ROOT / "templates" / "anticone.toml", 6.0)][:steps]
    body = 'device = "dev.toml"\nmode = "dither"\n' + "".join(
        f'[[step]]\ndesign = "{d.as_posix()}"\nset = {{ size = 8.0 }}\noffset_mm = [{x}, 0.0]\n'
        "exposure_s = 2.0\n" for d, x in designs)
    path.write_text(body)
    return path


@pytest.fixture
def two_step_run(run, tmp_path):
    write_profile(tmp_path / "dev.toml", packing='"1bit"')
    res = run("frames", sequence(tmp_path / "two.toml", 2), "--out", "f")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in Path("f").glob("frame_*.png")) == ["frame_0000.png", "frame_0001.png"]
    return tmp_path


def test_rerun_with_force_removes_stale_frames_and_keeps_everything_else(run, two_step_run):
    Path("f/notes.txt").write_text("lab notes")
    Path("f/frame_9999.png").write_bytes(b"not ours")  # a frame name the manifest never listed
    Path("f/sub").mkdir()
    Path("f/sub/frame_0001.png").write_bytes(b"in a subfolder")
    one = sequence(two_step_run / "one.toml", 1)
    refused = run("frames", one, "--out", "f")
    assert refused.exit_code == 2 and "--force" in refused.stderr
    assert Path("f/frame_0001.png").exists()
    res = run("frames", one, "--out", "f", "--force")
    assert res.exit_code == 0, res.output
    assert "removed 2 frame(s) of the previous run (frame_0000.png, frame_0001.png)" in res.output
    body = check_manifest(Path("f"))
    assert [f["file"] for f in body["frames"]] == ["frame_0000.png"] and body["complete"]
    assert sorted(p.name for p in Path("f").iterdir()) == [
        "frame_0000.png", "frame_9999.png", "manifest.json", "notes.txt", "sub"]
    assert Path("f/sub/frame_0001.png").read_bytes() == b"in a subfolder"


def _forge(folder: Path, entries: list) -> None:
    body = json.loads((folder / "manifest.json").read_text())
    body["frames"] = entries
    (folder / "manifest.json").write_text(json.dumps(body))


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_hostile_manifest_entries_delete_nothing(run, two_step_run):
    outside = two_step_run / "x"
    outside.write_text("outside the folder")
    victim = two_step_run / "victim.png"
    victim.write_bytes(b"absolute")
    Path("f/sub").mkdir()
    Path("f/sub/frame_0002.png").write_bytes(b"nested")
    Path("f/frame_0003.png").mkdir()  # a folder with a frame's name
    Path("f/cal.json").write_text("{}")
    os.symlink(outside, "f/frame_0004.png")
    entries = [{"file": name, "sha256": _sha(p)} for name, p in [
        ("../x", outside), (str(victim), victim), ("sub/frame_0002.png", Path("f/sub/frame_0002.png")),
        ("sub", Path("f/sub/frame_0002.png")), ("cal.json", Path("f/cal.json")),
        ("frame_0004.png", outside), ("..", outside)]]
    entries += [{"file": "frame_0003.png", "sha256": "0" * 64},
                {"file": "frame_0000.png", "sha256": "0" * 64},  # changed since: kept
                {"file": 7}, "frame_0001.png"]
    _forge(Path("f"), entries)
    found = previous_frames("f")
    assert found.removable == ()
    assert len(found.notes) == len(entries)  # each kept entry is reported
    assert remove_frames("f", ("../x", str(victim), "sub", "frame_0003.png", "frame_0004.png")) == []
    res = run("frames", sequence(two_step_run / "one.toml", 1), "--out", "f", "--force")
    assert res.exit_code == 0, res.output
    assert "removed" not in res.output and "warning: f/frame_0000.png changed since" in res.output
    assert outside.read_text() == "outside the folder" and victim.read_bytes() == b"absolute"
    assert Path("f/sub/frame_0002.png").exists() and Path("f/frame_0003.png").is_dir()
    assert Path("f/frame_0004.png").is_symlink() and Path("f/cal.json").exists()
    assert Path("f/frame_0001.png").exists()  # listed only by a malformed entry: kept
    check_manifest(Path("f"))


@pytest.mark.parametrize("text", ["not json", '{"schema": "maskgen-calibration", "frames": '
                                  '[{"file": "frame_0001.png"}]}', "[1, 2]"])
def test_a_manifest_of_another_kind_deletes_nothing(run, two_step_run, text):
    Path("f/manifest.json").write_text(text)
    res = run("frames", sequence(two_step_run / "one.toml", 1), "--out", "f", "--force")
    assert res.exit_code == 0, res.output
    assert "is not a maskgen-frames manifest; no old frame removed" in res.output
    assert Path("f/frame_0001.png").exists()


def test_interrupted_rerun_never_lists_a_stale_frame(run, two_step_run, monkeypatch):
    import maskgen.cli.frames as frames_cli

    real = frames_cli.atomic_write

    def interrupt_at_first_frame(path, data, **kw):
        if Path(path).name.startswith("frame_"):
            raise KeyboardInterrupt
        return real(path, data, **kw)

    monkeypatch.setattr(frames_cli, "atomic_write", interrupt_at_first_frame)
    res = run("frames", sequence(two_step_run / "two.toml", 2), "--out", "f", "--force")
    assert res.exit_code == 130
    body = check_manifest(Path("f"))  # every listed frame exists with its checksum
    assert body["frames"] == [] and body["complete"] is False
    assert not list(Path("f").glob("frame_*.png"))  # the old run's frames are gone, not stale
