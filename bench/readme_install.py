"""The README's examples after a real non-editable install, from an empty folder.

    python bench/readme_install.py              # the committed tree (git archive HEAD)
    python bench/readme_install.py --worktree   # the working tree as it is

Builds a fresh virtual environment (no system site-packages, so no editable maskgen can
leak in), runs ``pip install .`` on a copy of the repository, checks that ``import
maskgen`` comes from that environment, then runs every README example that needs no lab
data, in order, in an empty folder, as separate ``maskgen`` processes.  Prints a table
of seconds per step; exits 1 if any step fails.  Too slow for the test suite
(tests/test_readme.py runs the same examples in-process instead).
"""
from __future__ import annotations

import argparse
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.test_readme import readme_commands  # noqa: E402  (the one README parser)


def _run(args: list[str], cwd: Path) -> tuple[float, subprocess.CompletedProcess]:
    start = time.perf_counter()
    done = subprocess.run(args, cwd=cwd, capture_output=True, text=True)
    return time.perf_counter() - start, done


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worktree", action="store_true", help="install the working tree, not HEAD")
    parser.add_argument("--keep", action="store_true", help="keep the temporary folder")
    opts = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="maskgen-readme-"))
    rows: list[tuple[str, float, str]] = []
    try:
        source = tmp / "source"
        if opts.worktree:
            shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
                ".git", ".venv", "output", "__pycache__", "*.egg-info", ".hypothesis", "build"))
        else:
            source.mkdir()
            archive = subprocess.run(["git", "-C", str(ROOT), "archive", "HEAD"], check=True,
                                     capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", str(source)], input=archive, check=True)
        venv = tmp / "venv"
        for label, args in (("python -m venv", [sys.executable, "-m", "venv", str(venv)]),
                            ("pip install .", [str(venv / "bin" / "pip"), "install", "-q", str(source)])):
            seconds, done = _run(args, tmp)
            rows.append((label, seconds, "ok" if done.returncode == 0 else done.stderr.strip()[-300:]))
            if done.returncode:
                return _report(rows, 1)
        empty = tmp / "empty"
        empty.mkdir()
        where = subprocess.run([str(venv / "bin" / "python"), "-c", "import maskgen; print(maskgen.__file__)"],
                               cwd=empty, capture_output=True, text=True).stdout.strip()
        inside = where.startswith(str(venv))
        rows.append((f"import maskgen -> {where}", 0.0, "ok" if inside else "NOT the installed copy"))
        failed = not inside
        for command, comment in readme_commands():
            if comment.startswith("your"):
                continue
            args = shlex.split(command)
            seconds, done = _run([str(venv / "bin" / args[0]), *args[1:]], empty)
            status = "ok" if done.returncode == 0 else f"exit {done.returncode}: {done.stderr.strip()[-200:]}"
            failed |= done.returncode != 0
            rows.append((command, seconds, status))
        return _report(rows, 1 if failed else 0)
    finally:
        if opts.keep:
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


def _report(rows: list[tuple[str, float, str]], code: int) -> int:
    print(f"readme_install ({time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"python {platform.python_version()})")
    print("| step | s | status |\n|---|---|---|")
    for label, seconds, status in rows:
        print(f"| `{label}` | {seconds:.2f} | {status} |")
    print(f"total {sum(s for _, s, _ in rows):.1f} s")
    return code


if __name__ == "__main__":
    sys.exit(main())
