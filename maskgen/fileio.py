"""Safe file output: plan every output first, never overwrite without ``force``, never
leave a truncated file.

A command first hands all its output paths to :func:`plan_outputs`, which resolves
them (``..``, symbolic links, hard links) and refuses two outputs that are one file,
an output that is one of the command's inputs, and an existing file without ``force``
-- before anything is written.  Every writer then produces bytes (or writes to a
temporary path) and hands them to :func:`atomic_write`, which writes a temporary file
in the destination folder and renames it into place, so an interrupted run leaves
either the old file or nothing.  Once a command knows the bytes of all its files, it
hands their sizes to :func:`require_output_space`, which refuses them all -- before the
first is written -- when a file system's free space cannot hold them together.

Temporary files are named ``.<name>.<pid>.<random>.part<suffix>``; a process killed
outright (SIGKILL, power loss) cannot remove its own, so :func:`atomic_write` removes
those of dead processes for the same destination before writing.
"""
from __future__ import annotations

import errno
import os
import re
import shutil
import tempfile
import time
from pathlib import Path
from typing import Callable, Iterable, Sequence

from maskgen.errors import OutputCollisionError, OutputExistsError, OutputWriteError, ResourceError
from maskgen.resources import format_bytes, require_disk_space

#: Temporary files of the naming scheme before the pid was part of it are removed once
#: they are this old (s): no write takes that long between creating and renaming.
LEGACY_PART_AGE_S = 3600.0


def _exists(path: Path) -> bool:
    """True for files, folders and symbolic links, dangling ones included."""
    return os.path.lexists(path)


def check_writable(path: str | os.PathLike, force: bool) -> Path:
    """Raise :class:`OutputExistsError` if ``path`` exists and ``force`` is false.

    A dangling symbolic link counts as existing (writing would replace the link), and
    a folder is never writable as a file; a path through a file (``a.json/b.png``) raises
    :class:`OutputWriteError`.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputExistsError(f"{path} is a folder; name a file")
    folder = _existing_folder(path)
    if not folder.is_dir():  # a file where a folder of the path should be: caught before any write
        raise OutputWriteError(f"{path}: cannot write ({folder} is a file, not a folder); "
                               "nothing was written")
    if _exists(path) and not force:
        if path.is_symlink() and not path.exists():
            raise OutputExistsError(f"{path} exists (a symbolic link to {os.readlink(path)}, "
                                    "which does not exist); pass --force to replace the link")
        raise OutputExistsError(f"{path} exists; pass --force to overwrite it")
    return path


def _identity(path: Path) -> tuple[str, tuple[int, int] | None]:
    """Where writing ``path`` lands: the resolved path, and the (device, inode) of the
    file it names if that exists.  Writing replaces a symbolic link, not its target,
    but two outputs reaching one target through links are still one file to a user."""
    resolved = os.path.normcase(os.path.realpath(path))
    try:
        st = os.stat(path)
    except OSError:
        return resolved, None
    return resolved, (st.st_dev, st.st_ino)


def plan_outputs(outputs: Iterable[tuple[str, str | os.PathLike] | str | os.PathLike], *,
                 force: bool, inputs: Sequence[str | os.PathLike] = ()) -> list[Path]:
    """Check every output of one command before the first is written.

    Parameters
    ----------
    outputs : iterable of ``(label, path)`` or paths
        ``label`` says where the path came from in the user's words (``"--out"``,
        ``"--report"``); ``None`` paths are skipped.
    force : bool
        Whether existing files may be replaced.
    inputs : sequence of paths
        Files the command reads; no output may be one of them, even with ``force``.

    Returns
    -------
    list of Path
        The output paths, in order (``None`` entries dropped).

    Raises
    ------
    OutputCollisionError
        Two outputs are the same file (same path once ``..`` and links are resolved,
        or the same inode), or an output is an input.
    OutputExistsError
        An output exists (a dangling link included) and ``force`` is false, or is a folder.
    """
    seen: dict[object, str] = {}
    paths: list[Path] = []
    for item in outputs:
        label, raw = item if isinstance(item, tuple) else ("output", item)
        if raw is None:
            continue
        path = Path(raw)
        what = f"{label} {path}"
        resolved, inode = _identity(path)
        for key in (("path", resolved), ("inode", inode)):
            if key[1] is None:
                continue
            if key in seen:
                raise OutputCollisionError(f"{what} is the same file as {seen[key]}; "
                                           "give each output its own path (nothing was written)")
            seen[key] = what
        paths.append(path)
    for raw in inputs:
        if raw is None:
            continue
        resolved, inode = _identity(Path(raw))
        for key in (("path", resolved), ("inode", inode)):
            if key[1] is not None and key in seen:
                raise OutputCollisionError(f"{seen[key]} is the input file {raw}; an output "
                                           "never replaces an input (nothing was written)")
    for path in paths:
        check_writable(path, force)
    return paths


def _existing_folder(path: Path) -> Path:
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder


def require_output_space(outputs: Iterable[tuple[str | os.PathLike, int]]) -> None:
    """Refuse a command's files, before the first is written, when they do not fit.

    ``outputs`` are ``(path, size in bytes)`` in the order they will be written.  For
    each file system the space needed is the largest, over the writes, of what the files
    written so far added (a replaced file gives its own size back once renamed over)
    plus the file being written (its temporary copy sits beside the file it replaces).

    Raises
    ------
    ResourceError
        Naming the files, their total size, the folder and its free space.
    """
    groups: dict[int, list] = {}
    for raw, size in outputs:
        path = Path(raw)
        folder = _existing_folder(path)
        try:
            device = os.stat(folder).st_dev
        except OSError:
            continue
        old = 0
        try:
            if not path.is_symlink():  # a link is replaced, its target kept
                old = os.stat(path).st_size
        except OSError:
            pass
        groups.setdefault(device, [folder, []])[1].append((path, int(size), old))
    for folder, items in groups.values():
        running = peak = 0
        for _, new, old in items:
            peak = max(peak, running + new)
            running += new - old
        try:
            free = shutil.disk_usage(folder).free
        except OSError:
            continue
        if peak > free:
            names = ", ".join(str(p) for p, _, _ in items[:3]) + (" ..." if len(items) > 3 else "")
            total = sum(n for _, n, _ in items)
            raise ResourceError(f"{len(items)} file(s) ({names}) would take {format_bytes(total)} "
                                f"but {folder} has {format_bytes(free)} free; nothing was written")


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True  # another user's process (or a number no process has): keep its file
    return True


def stale_parts(path: str | os.PathLike) -> list[Path]:
    """Temporary files for ``path`` left by writers that no longer run.

    Matches ``.<name>.<pid>.<random>.part<suffix>`` whose pid is not alive, and the
    older ``.<name>.<random>.part<suffix>`` (no pid) once older than
    :data:`LEGACY_PART_AGE_S`.
    """
    path = Path(path)
    name, suffix = re.escape(path.name), re.escape(path.suffix)
    with_pid = re.compile(rf"^\.{name}\.(\d+)\.[A-Za-z0-9_]+\.part{suffix}$")
    legacy = re.compile(rf"^\.{name}\.[A-Za-z0-9_]{{8}}\.part{suffix}$")
    folder = path.parent
    out = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return out
    now = time.time()
    for entry in entries:
        m = with_pid.match(entry.name)
        if m and not _pid_alive(int(m.group(1))):
            out.append(folder / entry.name)
        elif not m and legacy.match(entry.name):
            try:
                if now - entry.stat(follow_symlinks=False).st_mtime > LEGACY_PART_AGE_S:
                    out.append(folder / entry.name)
            except OSError:
                pass
    return out


def remove_stale_parts(path: str | os.PathLike) -> list[Path]:
    """Remove :func:`stale_parts` of ``path``; returns what was removed."""
    removed = []
    for part in stale_parts(path):
        try:
            part.unlink()
            removed.append(part)
        except OSError:
            pass
    return removed


def _write_error(path: Path, exc: OSError, existed: bool) -> OutputWriteError:
    reason = exc.strerror or str(exc)
    if exc.errno == errno.EFBIG:
        reason = "file too large for this file system or the process's file-size limit"
    state = "the existing file is unchanged" if existed else "nothing was written there"
    return OutputWriteError(f"{path}: cannot write ({reason}); {state}")


def atomic_write(path: str | os.PathLike, data: bytes | Callable[[Path], None], *,
                 force: bool = False) -> Path:
    """Write ``data`` (bytes, or a function that writes to a given temporary path).

    The temporary file lives beside the destination and is renamed over it only once
    complete; on any error it is removed.  Operating-system errors (disk full,
    read-only folder, no permission) are raised as :class:`OutputWriteError` naming
    ``path`` -- never the temporary file.
    """
    path = check_writable(path, force)
    existed = _exists(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _write_error(path, exc, existed) from None
    remove_stale_parts(path)
    if isinstance(data, (bytes, bytearray)):
        require_disk_space(path, len(data))
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.",
                                   suffix=".part" + path.suffix, dir=path.parent)
    except OSError as exc:
        raise _write_error(path, exc, existed) from None
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    try:
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), 0o666 & ~umask)  # mkstemp makes 0600; outputs are ordinary files
            if isinstance(data, (bytes, bytearray)):
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        if not isinstance(data, (bytes, bytearray)):
            data(tmp_path)
        if not force and _exists(path):
            raise OutputExistsError(f"{path} appeared while writing; pass --force to overwrite it")
        os.replace(tmp_path, path)
    except OSError as exc:
        tmp_path.unlink(missing_ok=True)
        if isinstance(exc, OutputExistsError):
            raise
        raise _write_error(path, exc, existed) from None
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise
    return path
