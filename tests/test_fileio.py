"""Output planning and atomic writes: collisions, links, stale temporary files, OS errors."""
from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from maskgen.cli.main import cli
from maskgen.errors import OutputCollisionError, OutputExistsError, OutputWriteError
from maskgen.fileio import atomic_write, plan_outputs, stale_parts


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _run(args, cwd):
    old = os.getcwd()
    os.chdir(cwd)
    try:
        return CliRunner().invoke(cli, args)
    finally:
        os.chdir(old)


# -- planning --------------------------------------------------------------------------
def test_same_path_written_two_ways_is_refused(tmp_path):
    (tmp_path / "sub").mkdir()
    for second in (tmp_path / "m.svg", tmp_path / "." / "m.svg", tmp_path / "sub" / ".." / "m.svg"):
        with pytest.raises(OutputCollisionError, match="same file"):
            plan_outputs([("--out", tmp_path / "m.svg"), ("--report", second)], force=True)


def test_symlink_and_hard_link_to_one_file_are_one_file(tmp_path):
    target = tmp_path / "m.svg"
    target.write_text("x")
    (tmp_path / "link.svg").symlink_to(target)
    os.link(target, tmp_path / "hard.svg")
    with pytest.raises(OutputCollisionError):
        plan_outputs([("--out", target), ("--report", tmp_path / "link.svg")], force=True)
    with pytest.raises(OutputCollisionError):
        plan_outputs([("--out", target), ("--report", tmp_path / "hard.svg")], force=True)
    # a link folder leading to the same place
    (tmp_path / "alias").symlink_to(tmp_path, target_is_directory=True)
    with pytest.raises(OutputCollisionError):
        plan_outputs([("--out", tmp_path / "new.svg"), ("--out", tmp_path / "alias" / "new.svg")],
                     force=False)


def test_output_may_not_be_an_input_even_with_force(tmp_path):
    src = tmp_path / "in.svg"
    src.write_text("x")
    with pytest.raises(OutputCollisionError, match="input"):
        plan_outputs([("--json", src)], force=True, inputs=[src])
    assert plan_outputs([("--json", tmp_path / "o.json")], force=False, inputs=[src]) == [
        tmp_path / "o.json"]


def test_dangling_symlink_counts_as_existing(tmp_path):
    link = tmp_path / "m.svg"
    link.symlink_to(tmp_path / "nowhere.svg")
    with pytest.raises(OutputExistsError, match="symbolic link"):
        plan_outputs([link], force=False)
    with pytest.raises(OutputExistsError):
        atomic_write(link, b"new")
    assert link.is_symlink() and not (tmp_path / "nowhere.svg").exists()
    atomic_write(link, b"new", force=True)  # --force replaces the link itself
    assert not link.is_symlink() and link.read_bytes() == b"new"


# -- the cases through the CLI -------------------------------------------------------
def test_report_on_the_mask_is_refused_and_nothing_written(tmp_path):
    r = _run(["cone", "--lambda", "0.8", "--size", "20", "--out", "m.svg", "--report", "m.svg",
              "--force"], tmp_path)
    assert r.exit_code == 2
    assert "same file" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "m.svg").exists()
    # an existing mask stays as it was
    (tmp_path / "m.svg").write_text("old mask")
    before = _sha(tmp_path / "m.svg")
    r = _run(["cone", "--out", "m.svg", "--report", "m.svg", "--force"], tmp_path)
    assert r.exit_code == 2 and _sha(tmp_path / "m.svg") == before


def test_repeated_out_writes_nothing(tmp_path):
    r = _run(["cone", "--out", "m.svg", "--out", "m.svg"], tmp_path)
    assert r.exit_code == 2 and "same file" in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_dangling_symlink_out_needs_force(tmp_path):
    (tmp_path / "link.svg").symlink_to("nowhere.svg")
    r = _run(["cone", "--out", "link.svg"], tmp_path)
    assert r.exit_code == 2 and "pass --force" in r.stderr
    assert (tmp_path / "link.svg").is_symlink()


def test_check_json_may_not_replace_the_checked_file(tmp_path):
    assert _run(["cone", "--out", "m.svg"], tmp_path).exit_code == 0
    before = _sha(tmp_path / "m.svg")
    r = _run(["check", "m.svg", "--json", "m.svg", "--force"], tmp_path)
    assert r.exit_code == 2 and "input" in r.stderr and _sha(tmp_path / "m.svg") == before


# -- temporary files ----------------------------------------------------------------------
def _part_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if ".part" in p.name)


def test_sigkill_leftover_is_removed_by_the_next_write(tmp_path):
    dest = tmp_path / "m.svg"
    script = textwrap.dedent(f"""
        import time
        from maskgen.fileio import atomic_write
        def slow(tmp):
            tmp.write_bytes(b"half")
            time.sleep(60)
        atomic_write({str(dest)!r}, slow)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script])
    try:
        deadline = time.monotonic() + 30
        while not _part_files(tmp_path) and time.monotonic() < deadline:
            time.sleep(0.02)
        assert _part_files(tmp_path), "the writer never created its temporary file"
        assert stale_parts(dest) == []  # its writer is alive: not stale
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    assert len(_part_files(tmp_path)) == 1 and stale_parts(dest) == _part_files(tmp_path)
    atomic_write(dest, b"whole")
    assert dest.read_bytes() == b"whole" and _part_files(tmp_path) == []


def test_other_destinations_leftovers_are_kept(tmp_path):
    other = tmp_path / ".other.svg.999999999.abcdefgh.part.svg"
    other.write_bytes(b"x")
    atomic_write(tmp_path / "m.svg", b"y")
    assert other.exists()


# -- operating-system errors name the destination ---------------------------------------------
def _write_in_child(tmp_path: Path, setup: str) -> subprocess.CompletedProcess:
    script = textwrap.dedent(f"""
        import resource, signal, sys
        from maskgen.fileio import atomic_write
        from maskgen.errors import OutputWriteError
        {setup}
        try:
            atomic_write({str(tmp_path / "m.bin")!r}, b"x" * 100_000)
        except OutputWriteError as exc:
            print(exc)
            sys.exit(3)
    """)
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("setup, reason", [
    # the file system refuses the bytes (what a full disk does to write())
    ("signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
     "resource.setrlimit(resource.RLIMIT_FSIZE, (1000, resource.RLIM_INFINITY))", "too large"),
    # the temporary file cannot be created (as in a read-only folder)
    ("import os; n = len(os.listdir('/proc/self/fd')) - 1; "
     "resource.setrlimit(resource.RLIMIT_NOFILE, (n, n))", "open files"),
])
def test_write_errors_name_the_destination_not_the_part_file(tmp_path, setup, reason):
    r = _write_in_child(tmp_path, setup)
    assert r.returncode == 3, r.stderr
    message = r.stdout.strip()
    assert message.startswith(str(tmp_path / "m.bin") + ": cannot write")
    assert reason in message and ".part" not in message
    assert list(tmp_path.iterdir()) == []


def test_cli_disk_full_message_names_the_file(tmp_path):
    script = ("import resource, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
              "resource.setrlimit(resource.RLIMIT_FSIZE, (2000, resource.RLIM_INFINITY)); "
              "sys.argv = ['maskgen', 'cone', '--out', 'm.svg']; "
              "from maskgen.cli.main import main; main()")
    r = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "maskgen: error: m.svg: cannot write (file too large for this file system or the "
        "process's file-size limit); nothing was written there"]
    assert list(tmp_path.iterdir()) == []


def test_write_error_is_an_oserror_and_a_maskgen_error():
    from maskgen.errors import MaskgenError
    assert issubclass(OutputWriteError, OSError) and issubclass(OutputWriteError, MaskgenError)


def test_outputs_are_summed_against_the_free_space_before_the_first_write(tmp_path):
    import shutil

    from maskgen.errors import ResourceError
    from maskgen.fileio import require_output_space

    free = shutil.disk_usage(tmp_path).free
    part = int(0.6 * free)  # each file fits alone, the two together do not
    require_output_space([(tmp_path / "a.png", part)])
    with pytest.raises(ResourceError, match=r"2 file\(s\) \(.*a\.png, .*b\.json\) would take .* free; "
                                            "nothing was written"):
        require_output_space([(tmp_path / "a.png", part), (tmp_path / "b.json", part)])
    # a second file system is judged on its own free space
    other = Path("/dev/shm")
    if other.is_dir() and os.stat(other).st_dev != os.stat(tmp_path).st_dev:
        require_output_space([(tmp_path / "a.png", part),
                              (other / "b.json", min(part, shutil.disk_usage(other).free // 2))])
    assert list(tmp_path.iterdir()) == []


def test_frames_never_writes_over_one_of_its_inputs(tmp_path):
    from PIL import Image

    (tmp_path / "fr").mkdir()
    Image.new("L", (912, 1140), 200).save(tmp_path / "fr" / "preview.png")
    before = _sha(tmp_path / "fr" / "preview.png")
    template = Path(__file__).resolve().parents[1] / "templates" / "cone.toml"
    res = _run(["frames", str(template), "--device", "lcr4500", "--exposure", "1", "--out", "fr",
                "--flat", "fr/preview.png", "--preview", "--force"], tmp_path)
    assert res.exit_code == 2 and "is the input file fr/preview.png" in res.stderr
    assert _sha(tmp_path / "fr" / "preview.png") == before
    assert sorted(p.name for p in (tmp_path / "fr").iterdir()) == ["preview.png"]
