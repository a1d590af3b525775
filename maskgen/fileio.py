"""Safe file output: never overwrite without ``force``, never leave a truncated file.

Every writer in maskgen produces bytes (or writes to a temporary path) and hands them
to :func:`atomic_write`, which writes a temporary file in the destination folder and
renames it into place, so an interrupted run leaves either the old file or nothing.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

from maskgen.errors import OutputExistsError


def check_writable(path: str | os.PathLike, force: bool) -> Path:
    """Raise :class:`OutputExistsError` if ``path`` exists and ``force`` is false."""
    path = Path(path)
    if path.exists() and not force:
        raise OutputExistsError(f"{path} exists; pass --force to overwrite it")
    return path


def atomic_write(path: str | os.PathLike, data: bytes | Callable[[Path], None], *,
                 force: bool = False) -> Path:
    """Write ``data`` (bytes, or a function that writes to a given temporary path).

    The temporary file lives beside the destination and is renamed over it only once
    complete; on any error it is removed.
    """
    path = check_writable(path, force)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part" + path.suffix, dir=path.parent)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600; outputs are ordinary files
    try:
        if isinstance(data, (bytes, bytearray)):
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        else:
            os.close(fd)
            data(tmp_path)
        if not force and path.exists():
            raise OutputExistsError(f"{path} appeared while writing; pass --force to overwrite it")
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path
