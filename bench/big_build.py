"""Building big cone arrays (no rendering): old revision against new, on this machine.

``array(lam_par=0.8, size=200, nx=n, ny=n)`` for n = 20, 100, 200, each revision from
``git archive`` in a fresh subprocess (as in ``bench/big_layouts.py``), best of
``--repeat``; wall and CPU seconds, and the tip count as a check that both built the
same layout.

Usage::

    python bench/big_build.py --repeat 3
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from big_layouts import env_for, export  # noqa: E402

CASE = r"""
import json, sys, time
from maskgen.patterns import array
n = int(sys.argv[1])
w, c = time.perf_counter(), time.process_time()
layout = array(lam_par=0.8, size=200.0, nx=n, ny=n)
print(json.dumps([time.perf_counter() - w, time.process_time() - c, len(layout.tips)]))
"""


def run(src: Path, n: int) -> list:
    out = subprocess.run([sys.executable, "-c", CASE, str(n)], cwd=src, env=env_for(src),
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", default="e0c9e07")
    parser.add_argument("--new", default="HEAD")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        src = {k: export(r, Path(tmp)) for k, r in (("old", args.old), ("new", args.new))}
        rows = []
        for n in (20, 100, 200):
            best = {k: min((run(src[k], n) for _ in range(args.repeat)), key=lambda r: r[0])
                    for k in src}
            rows.append((n, best["old"], best["new"]))
    load = os.getloadavg()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, python "
          f"{platform.python_version()}, load average {load[0]:.1f} {load[1]:.1f} "
          f"{load[2]:.1f}; best of {args.repeat}\n")
    print(f"| cells | tips | {args.old} wall s | {args.old} CPU s | {args.new} wall s | "
          f"{args.new} CPU s |")
    print("|---|---|---|---|---|---|")
    for n, old, new in rows:
        assert old[2] == new[2], (n, old, new)
        print(f"| {n} x {n} | {new[2]} | {old[0]:.2f} | {old[1]:.2f} | {new[0]:.2f} | {new[1]:.2f} |")


if __name__ == "__main__":
    main()
