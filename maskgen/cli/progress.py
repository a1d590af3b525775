"""Progress lines on stderr while ``maskgen frames`` renders.

What is shown (stderr, so stdout keeps its one-result-per-line output):

* a sequence of several steps: one line as each step starts, ``step 2/3 <name>:
  rendering``, on a terminal or not;
* inside a frame, once it has run for :data:`MIN_S` (2 s) or is expected to (the rate
  of its longest stage so far, extrapolated): ``<stage> <percent> % (<elapsed> s)``.
  On a terminal this is one line rewritten in place at most every :data:`TTY_EVERY_S`
  and erased when the frame is done.  When stderr is not a terminal (a log file, a
  pipe, CI) a plain line is written at most every :data:`LOG_EVERY_S`, so a log gets
  a few lines per long frame rather than hundreds.

The library reports through ``progress(stage, done, total)`` callbacks
(:data:`maskgen.projector.frames.Progress`) and prints nothing itself; an interrupt
(Ctrl-C) propagates through them unchanged.
"""
from __future__ import annotations

import sys
import time
from typing import Callable, TextIO

#: A frame gets progress lines once it has run, or is expected to run, this long, s.
MIN_S = 2.0
#: The expectation is trusted once this much of the frame has run, s.
PREDICT_AFTER_S = 0.5
#: Shortest interval between rewrites of the terminal line, s.
TTY_EVERY_S = 0.25
#: Shortest interval between plain lines when stderr is not a terminal, s.
LOG_EVERY_S = 10.0


class FrameProgress:
    """Step lines and rate-limited frame progress (see the module docstring).

    Parameters
    ----------
    stream : text stream, optional
        Where to write (default: stderr).
    tty : bool, optional
        Whether ``stream`` is a terminal (default: ``stream.isatty()``).
    clock : callable
        Seconds, monotonic (injectable for tests).
    """

    def __init__(self, stream: TextIO | None = None, *, tty: bool | None = None,
                 clock: Callable[[], float] = time.monotonic):
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty()) if tty is None and isatty is not None else bool(tty)
        self.clock = clock
        self._label = ""
        self._start = 0.0
        self._last = -float("inf")
        self._live = 0  # characters of the terminal line on screen

    def step(self, k: int, n: int, name: str) -> Callable[[str, int, int], None]:
        """Start step ``k`` of ``n`` (1-based); returns the frame's progress callback."""
        self.done()
        self._label = f"step {k}/{n} {name}" if n > 1 else name
        if n > 1:
            self._write(f"{self._label}: rendering\n")
        self._start = self.clock()
        self._last = -float("inf")
        return self.report

    def report(self, stage: str, done: int, total: int) -> None:
        """The library's ``progress(stage, done, total)`` callback."""
        now = self.clock()
        elapsed = now - self._start
        fraction = done / total if total > 0 else 0.0
        expected = elapsed / fraction if fraction > 0 else 0.0
        if elapsed < MIN_S and not (elapsed >= PREDICT_AFTER_S and expected >= MIN_S):
            return
        if now - self._last < (TTY_EVERY_S if self.tty else LOG_EVERY_S):
            return
        self._last = now
        text = f"  {self._label}: {stage} {100 * fraction:.0f} % ({elapsed:.1f} s)"
        if self.tty:
            self._write("\r" + text.ljust(self._live))
            self._live = len(text)
        else:
            self._write(text + "\n")

    def done(self) -> None:
        """Erase the terminal line, if one is showing."""
        if self._live:
            self._write("\r" + " " * self._live + "\r")
            self._live = 0

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()
