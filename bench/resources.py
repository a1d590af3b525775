"""Memory estimates (maskgen.resources) against the measured peak, per command.

Every case runs ``python -m maskgen ...`` in a fresh subprocess with
``MASKGEN_RESOURCE_LOG`` pointing at a file, so each ``resources.require`` the command
makes records its estimate (resident memory then + what the step adds); the child's
peak resident memory comes from ``os.wait4`` (``ru_maxrss``).  The table shows the
largest estimate the command made, the measured peak, their ratio (> 1: the estimate
is on the safe side), the wall time, and the step whose estimate was the largest.
Cases are chosen so each estimated step dominates its command's memory.

Usage (the section for bench/RESULTS.md on stdout, progress on stderr)::

    python bench/resources.py >> bench/RESULTS.md
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = [
    # (label, arguments)
    ("disk map 1040 px", "disk sphere --radius 10 --curvature-radius 12 --calibration demo --out d.png"),
    ("disk map 4158 px", "disk sphere --radius 10 --curvature-radius 12 --calibration demo --out d.png --dpi 4800"),
    ("disk map 8316 px", "disk sphere --radius 10 --curvature-radius 12 --calibration demo --out d.png --dpi 9600"),
    ("disk 1e5 samples", "disk sphere --radius 10 --curvature-radius 12 --calibration demo --out d.png --dpi 300 --samples 100000"),
    ("disk 1e6 samples", "disk sphere --radius 10 --curvature-radius 12 --calibration demo --out d.png --dpi 300 --samples 1000000"),
    ("array 50 x 50", "array --nx 50 --ny 50 --out a.svg"),
    ("array 100 x 100", "array --nx 100 --ny 100 --out a.svg --report"),
    ("relax cone 0.6 mm", "relax --mesh-size 0.6 --max-iter 2 --out r.ply cone --lambda 0.8 --size 20"),
    ("relax cone 0.28 mm", "relax --mesh-size 0.28 --max-iter 2 --out r.ply cone --lambda 0.8 --size 20"),
    ("relax cone 0.2 mm", "relax --mesh-size 0.2 --max-iter 2 --out r.ply cone --lambda 0.8 --size 20"),
    ("relax disk 0.25 mm", "relax --mesh-size 0.25 --max-iter 2 --out r.ply disk sphere --radius 10 --curvature-radius 12"),
    ("check array 100 x 100 SVG", "check a100.svg"),
    ("check array 100 x 100 DXF", "check a100.dxf"),
    ("calibrate 1e5 rows", "calibrate material rows1e5.csv --out c.json"),
]


def _prepare(folder: Path) -> None:
    """Inputs the check and calibrate cases read."""
    import numpy as np

    subprocess.run([sys.executable, "-m", "maskgen", "array", "--nx", "100", "--ny", "100",
                    "--out", "a100.svg", "--out", "a100.dxf"], cwd=folder, check=True,
                   capture_output=True)
    rng = np.random.default_rng(0)
    intensity = np.sort(rng.uniform(0, 20, 100_000))
    lam = 1 - 0.3 * intensity / (intensity + 5) + rng.normal(0, 0.002, intensity.size)
    with open(folder / "rows1e5.csv", "w") as fh:
        fh.write("intensity_mw_cm2,lambda_par\n")
        np.savetxt(fh, np.column_stack([intensity, lam]), delimiter=",", fmt="%.6f")


def run_case(args: str, folder: Path) -> dict:
    log = folder / "estimates.jsonl"
    log.unlink(missing_ok=True)
    for p in folder.glob("[dar].*"):
        p.unlink()
    for p in folder.glob("c.json"):
        p.unlink()
    env = {**os.environ, "MASKGEN_RESOURCE_LOG": str(log)}
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "maskgen", *args.split()], cwd=folder, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    err = proc.stderr.read().decode().strip().splitlines()
    records = [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []
    top = max(records, key=lambda r: r["estimate_bytes"]) if records else None
    return {"peak": usage.ru_maxrss * 1024, "wall": wall, "code": os.waitstatus_to_exitcode(status),
            "estimate": top["estimate_bytes"] if top else None, "step": top["step"] if top else "-",
            "last": err[-1] if err else ""}


def table(rows) -> str:
    lines = ["| command | largest estimated step | estimate MiB | measured peak MiB | "
             "estimate / peak | s | exit |", "|---|---|---|---|---|---|---|"]
    for label, args, r in rows:
        est = r["estimate"]
        ratio = f"{est / r['peak']:.2f}" if est else "-"
        lines.append(f"| {label} | {r['step']} | {est / 2**20:.0f} | {r['peak'] / 2**20:.0f} | "
                     f"{ratio} | {r['wall']:.1f} | {r['code']} |" if est else
                     f"| {label} | - | - | {r['peak'] / 2**20:.0f} | - | {r['wall']:.1f} | {r['code']} |")
    return "\n".join(lines)


def main() -> None:
    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="maskgen-bench-resources-") as tmp:
        folder = Path(tmp)
        _prepare(folder)
        for label, args in CASES:
            r = run_case(args, folder)
            rows.append((label, args, r))
            print(f"{label}: estimate {r['estimate']}, peak {r['peak']}, {r['wall']:.1f} s "
                  f"exit {r['code']} {r['last'][:120]}", file=sys.stderr, flush=True)
    load = os.getloadavg()[0]
    print(f"\n## resources ({datetime.date.today().isoformat()}, {platform.machine()}, "
          f"{os.cpu_count()} cores, python {platform.python_version()})\n"
          "Command: `python bench/resources.py >> bench/RESULTS.md`\n\n"
          "Each command in a fresh process; estimate = the largest `maskgen.resources.require` "
          "estimate the command made (resident memory then + what the step adds), peak = the "
          "child's ru_maxrss. Commands (prefixed `maskgen`): "
          + "; ".join(f"{label}: `{args}`" for label, args, _ in rows)
          + f". Load average at the end {load:.1f} (a shared machine: times are not comparable "
          "across runs, memory is).\n")
    print(table(rows))


if __name__ == "__main__":
    main()
