"""The contract every maskgen invocation keeps, whatever it is given (issue 10, item 6).

* exit code 0, 1, 2 or 130 -- never an uncaught exception;
* no traceback and no Python warning on stderr; a refusal (2) is exactly one line
  ``maskgen: error: ...``;
* every file the command leaves is one it announced (``wrote PATH``), and a refusal
  leaves none;
* no temporary ``.part`` file is left behind.
"""
from __future__ import annotations

import os
import tempfile
import traceback
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from click.testing import CliRunner

from maskgen.cli.main import cli

EXIT_CODES = {0, 1, 2, 130}


def files_under(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() or p.is_symlink()}


def announced(stdout: str) -> set[str]:
    """Paths of ``wrote PATH`` / ``wrote PATH (what)`` lines, normalised."""
    out = set()
    for line in stdout.splitlines():
        if line.startswith("wrote "):
            path = line[len("wrote "):].split(" (", 1)[0].strip()
            out.add(os.path.normpath(path))
    return out


@contextmanager
def sandbox(inputs: dict[str, bytes | str] | None = None) -> Iterator[Path]:
    """A fresh working folder holding ``inputs`` (name -> content), as the current folder."""
    old = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="maskgen-fuzz-") as tmp:
        folder = Path(tmp)
        for name, content in (inputs or {}).items():
            path = folder / name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(content.encode() if isinstance(content, str) else content)
        os.chdir(folder)
        try:
            yield folder
        finally:
            os.chdir(old)


def check_invocation(args: list[str], folder: Path, *, env: dict | None = None):
    """Run ``maskgen ARGS`` in ``folder`` and assert the contract; returns the result."""
    args = [str(a) for a in args]
    before = files_under(folder)
    with warnings.catch_warnings(record=True) as caught:  # would reach a user's stderr
        warnings.simplefilter("always")
        result = CliRunner(env=env).invoke(cli, args, catch_exceptions=True)
    where = f"maskgen {' '.join(args)}"
    shown = [f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})" for w in caught
             if not issubclass(w.category, (DeprecationWarning, PendingDeprecationWarning))]
    assert not shown, f"{where}: warnings on stderr\n" + "\n".join(shown)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        tb = "".join(traceback.format_exception(*result.exc_info))
        raise AssertionError(f"{where}: uncaught {type(result.exception).__name__}\n{tb}")
    code = result.exit_code
    err = result.stderr
    assert code in EXIT_CODES, f"{where}: exit {code}\n{err}"
    assert "Traceback" not in err and "Warning:" not in err, f"{where}: stderr\n{err}"
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("maskgen: error: "), \
            f"{where}: a refusal must be one line\n{err}"
    new = {os.path.normpath(p) for p in files_under(folder) - before}
    parts = [p for p in files_under(folder) if ".part" in Path(p).name]
    assert not parts, f"{where}: temporary files left: {parts}"
    if code == 2:
        assert not new, f"{where}: refused but wrote {sorted(new)}"
    else:
        unannounced = new - announced(result.stdout)
        assert not unannounced, f"{where}: files not announced: {sorted(unannounced)}\n{result.stdout}"
    return result
