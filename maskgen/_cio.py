"""Capture what C libraries print to the process's stdout/stderr file descriptors.

gdstk prints ``[GDSTK] ...`` to descriptor 2 on a read error and SuperLU ``Can't
expand MemType ...`` to descriptor 1 when it runs out of memory; maskgen reports each
as one line of its own, so those lines are caught here (Python's ``sys.stdout`` cannot
see them: they bypass it).
"""
from __future__ import annotations

import os
import sys
import tempfile
from contextlib import contextmanager
from typing import Callable, Iterator


@contextmanager
def captured_fds(*fds: int) -> Iterator[Callable[[], list[str]]]:
    """Send file descriptors ``fds`` (1, 2) to a temporary file for the block; yields a
    function returning the captured lines once the block has ended."""
    lines: list[str] = []
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, ValueError, OSError):
            pass
    saved = []
    with tempfile.TemporaryFile() as sink:
        try:
            for fd in fds:
                try:
                    saved.append((fd, os.dup(fd)))
                except OSError:  # not open: nothing to protect
                    continue
                os.dup2(sink.fileno(), fd)
            yield lambda: lines
        finally:
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)
            sink.seek(0)
            lines.extend(sink.read().decode("utf-8", "replace").splitlines())
