"""One case of bench/frames_tradeoff.py's old-vs-new table, in a fresh process.

Usage::

    PYTHONPATH=<source tree> python bench/_frames_case.py RESULT.json frames <arguments>

Runs ``maskgen frames <arguments>`` from whichever tree ``PYTHONPATH`` names (this file
imports nothing of maskgen before that) and writes RESULT.json: the time spent in
``prepare_step`` (warp, levels, checks: the rendering) and in ``pack_images`` (PNG
encoding), wall and CPU, the whole command's time, the exit code, and the process's peak
resident memory (``ru_maxrss``), also as it was when the first frame started.  Both names
are looked up by the command at call time in every version, so wrapping them here times
exactly what the command runs.

Start it from a small process (the bench uses ``/usr/bin/time``): on Linux a process
forked from a large one starts with that one's resident size in ``ru_maxrss``.
"""
from __future__ import annotations

import json
import resource
import sys
import time

started = time.perf_counter()


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: KiB


def main() -> None:
    result_path, args = sys.argv[1], sys.argv[2:]
    import maskgen.projector.manifest as manifest
    import maskgen.projector.sequence as sequence

    timing = {"render_s": 0.0, "pack_s": 0.0, "render_cpu_s": 0.0, "pack_cpu_s": 0.0,
              "rss_at_first_frame_mb": None}
    prepare_step, pack_images = sequence.prepare_step, manifest.pack_images

    def timed_prepare(*a, **k):
        if timing["rss_at_first_frame_mb"] is None:
            timing["rss_at_first_frame_mb"] = rss_mb()
        t, c = time.perf_counter(), time.process_time()
        try:
            return prepare_step(*a, **k)
        finally:
            timing["render_s"] += time.perf_counter() - t
            timing["render_cpu_s"] += time.process_time() - c

    def timed_pack(*a, **k):
        images = pack_images(*a, **k)
        while True:
            t, c = time.perf_counter(), time.process_time()
            try:
                item = next(images)
            except StopIteration:
                item = None
            timing["pack_s"] += time.perf_counter() - t
            timing["pack_cpu_s"] += time.process_time() - c
            if item is None:
                return
            yield item

    sequence.prepare_step, manifest.pack_images = timed_prepare, timed_pack
    from maskgen.cli.main import cli

    t0 = time.perf_counter()
    code = 0
    try:
        cli.main(args, prog_name="maskgen")
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    timing.update({"command_s": time.perf_counter() - t0, "process_s": time.perf_counter() - started,
                   "exit": code, "peak_rss_mb": rss_mb()})
    with open(result_path, "w") as fh:
        json.dump(timing, fh)


if __name__ == "__main__":
    main()
