"""``maskgen calibrate material`` on large lab files: rows -> seconds (issue 10: 1e6 rows <= 5 s).

A synthetic Hill curve (delta 0.3, i50 5 mW/cm2, n 1) with 0.002 noise at uniformly
random intensities in [0, 20] mW/cm2 (fixed seed), written as a CSV; each size runs in a
fresh process (``python -m maskgen calibrate material rows.csv --out cal.json``), timed as
wall seconds and the child's CPU seconds (user + system, from ``os.wait4``), best of
``--repeat``; and, in this process, the stages: reading the CSV, fitting, encoding the
JSON.

Usage (the section for bench/RESULTS.md on stdout)::

    python bench/calibration_rows.py >> bench/RESULTS.md
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def write_csv(path: Path, rows: int) -> None:
    rng = np.random.default_rng(0)
    intensity = rng.uniform(0, 20, rows)
    lam = 1 - 0.3 * intensity / (intensity + 5) + rng.normal(0, 0.002, rows)
    with open(path, "w") as fh:
        fh.write("intensity_mw_cm2,lambda_par\n")
        np.savetxt(fh, np.column_stack([intensity, lam]), delimiter=",", fmt="%.6f")


def command(folder: Path) -> tuple[float, float, int]:
    (folder / "cal.json").unlink(missing_ok=True)
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "maskgen", "calibrate", "material", "rows.csv",
                             "--out", "cal.json"], cwd=folder, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(proc.stderr.read().decode())
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss * 1024


def stages(folder: Path) -> tuple[float, float, float]:
    from maskgen.calibration import Calibration, dumps, fit_material, read_material_csv

    t0 = time.process_time()
    data = read_material_csv(folder / "rows.csv")
    t1 = time.process_time()
    fit = fit_material(data)
    t2 = time.process_time()
    dumps(Calibration(fit))
    return t1 - t0, t2 - t1, time.process_time() - t2


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--rows", type=int, nargs="+", default=[10_000, 100_000, 1_000_000])
    opts = parser.parse_args()
    lines = ["| rows | CSV MB | command wall s | command CPU s | peak MiB | read CPU s | fit CPU s | "
             "JSON CPU s |", "|---|---|---|---|---|---|---|---|"]
    with tempfile.TemporaryDirectory(prefix="maskgen-bench-cal-") as tmp:
        folder = Path(tmp)
        for rows in opts.rows:
            write_csv(folder / "rows.csv", rows)
            runs = [command(folder) for _ in range(opts.repeat)]
            wall = min(r[0] for r in runs)
            cpu = min(r[1] for r in runs)
            peak = min(r[2] for r in runs)
            parts = min((stages(folder) for _ in range(opts.repeat)), key=sum)
            size = (folder / "rows.csv").stat().st_size / 1e6
            lines.append(f"| {rows:,} | {size:.1f} | {wall:.2f} | {cpu:.2f} | {peak / 2**20:.0f} | "
                         f"{parts[0]:.2f} | {parts[1]:.2f} | {parts[2]:.2f} |")
            print(lines[-1], file=sys.stderr, flush=True)
    print(f"\n## calibration_rows ({datetime.date.today().isoformat()}, {platform.machine()}, "
          f"{os.cpu_count()} cores, python {platform.python_version()})\n"
          f"Command: `python bench/calibration_rows.py >> bench/RESULTS.md`\n\n"
          "`maskgen calibrate material rows.csv --out cal.json` on synthetic Hill data "
          "(uniform random intensities, fixed seed), a fresh process per run, best of "
          f"{opts.repeat}; the stages in one process (CPU seconds). Load average at the end "
          f"{os.getloadavg()[0]:.1f} (a shared machine: wall times depend on it, CPU less).\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
