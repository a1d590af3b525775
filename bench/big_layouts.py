"""Where the time of a big layout goes, old revision against new, on this machine.

The case is issue 9's: ``maskgen array --lambda 0.8 --size 200 --nx 20 --ny 20`` to SVG,
PNG (2400 dpi: 19,843 px square), DXF and GDSII.  Each revision is exported with
``git archive`` into a temporary folder and run from there in fresh subprocesses, so
both see the same machine and neither sees the other's code (nor uncommitted work).

Two measurements per revision, each repeated ``--repeat`` times (the minimum is shown,
the least disturbed by other load):

* the stages in one process: import, build (incl. tips), tips alone, check, each format,
  report; wall and CPU (process time: all threads) seconds;
* the whole command as a user runs it: wall seconds and the child's CPU seconds, and
  the size of every file written.

Usage::

    python bench/big_layouts.py                  # baseline e0c9e07 against HEAD
    python bench/big_layouts.py --old e0c9e07 --new HEAD --repeat 3
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
ARGS = ["array", "--lambda", "0.8", "--size", "200", "--nx", "20", "--ny", "20"]
FORMATS = ("svg", "png", "dxf", "gds")

STAGES = r"""
import json, sys, time
def clock():
    return time.perf_counter(), time.process_time()
out = {}
def lap(name, start):
    w, c = clock()
    out[name] = [w - start[0], c - start[1]]
    return clock()
t = clock()
import maskgen
from maskgen.patterns import array
from maskgen.render import provenance, render_bytes
from maskgen.render.options import OutputFormat, RenderOptions
from maskgen.render.report import report_bytes
from maskgen.check import check_layout
from maskgen.layout import find_tips
t = lap("import", t)
layout = array(lam_par=0.8, size=200.0, nx=20, ny=20)
t = lap("build (incl. tips)", t)
find_tips(layout.lit, layout.sheet, layout.material)
t = lap("tips alone", t)
check_layout(layout)
t = lap("check", t)
options = RenderOptions()
prov = provenance(layout, command="bench")
sizes = {}
for fmt in ("svg", "png", "dxf", "gds"):
    sizes[fmt] = len(render_bytes(layout, OutputFormat(fmt), options, prov))
    t = lap(fmt, t)
report_bytes(layout, outputs=["a.svg"], options=options, provenance=prov)
t = lap("report", t)
print(json.dumps({"stages": out, "sizes": sizes}))
"""


SMALL_DXF = r"""
import json
from maskgen.patterns import anticone, array, bistrip, cone
from maskgen.render import provenance, render_bytes
from maskgen.render.options import OutputFormat, RenderOptions
sizes = {}
for layout in (cone(lam_par=0.8), anticone(lam_par=0.8), bistrip(lam_par=0.8), array(lam_par=0.8)):
    sizes[layout.name] = len(render_bytes(layout, OutputFormat("dxf"), RenderOptions(),
                                          provenance(layout)))
print(json.dumps(sizes))
"""


def export(rev: str, into: Path) -> Path:
    """``git archive`` of ``rev`` unpacked in ``into``; returns the folder."""
    dest = into / rev.replace("/", "_")
    dest.mkdir()
    blob = subprocess.run(["git", "-C", str(REPO), "archive", "--format=tar", rev],
                          check=True, capture_output=True).stdout
    tar = into / "src.tar"
    tar.write_bytes(blob)
    with tarfile.open(tar) as fh:
        fh.extractall(dest, filter="data")
    return dest


def env_for(src: Path) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(src)
    env.pop("MASKGEN_SKIP_BROWSER", None)
    return env


def stages(src: Path) -> dict:
    run = subprocess.run([sys.executable, "-c", STAGES], cwd=src, env=env_for(src),
                         check=True, capture_output=True, text=True)
    return json.loads(run.stdout.strip().splitlines()[-1])


def small_dxf(src: Path) -> dict:
    run = subprocess.run([sys.executable, "-c", SMALL_DXF], cwd=src, env=env_for(src),
                         check=True, capture_output=True, text=True)
    return json.loads(run.stdout.strip().splitlines()[-1])


def command(src: Path, work: Path, extra: tuple[str, ...] = ()) -> dict:
    outs = [a for f in FORMATS for a in ("--out", str(work / f"a.{f}"))] + list(extra)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "maskgen", *ARGS, *outs, "--force"], cwd=work,
                         env=env_for(src), capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if run.returncode:
        raise SystemExit(f"{src}: exit {run.returncode}: {run.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    sizes = {f: (work / f"a.{f}").stat().st_size for f in FORMATS}
    return {"wall": wall, "cpu": cpu, "sizes": sizes, "stderr": run.stderr}


def best(runs: list[dict]) -> dict:
    names = runs[0]["stages"]
    return {"stages": {n: [min(r["stages"][n][k] for r in runs) for k in (0, 1)] for n in names},
            "sizes": runs[0]["sizes"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--old", default="e0c9e07")
    parser.add_argument("--new", default="HEAD")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    revs = {"old": args.old, "new": args.new}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        src = {k: export(r, tmp) for k, r in revs.items()}
        results = {}
        for key, rev in revs.items():
            work = tmp / f"work-{key}"
            work.mkdir()
            results[key] = {"stages": best([stages(src[key]) for _ in range(args.repeat)]),
                            "command": min((command(src[key], work) for _ in range(args.repeat)),
                                           key=lambda r: r["wall"])}
        dxf = {key: small_dxf(src[key]) for key in revs}
        relieved = min((command(src["new"], tmp / "work-new", ("--min-feature", "10"))
                        for _ in range(args.repeat)), key=lambda r: r["wall"])
    load = os.getloadavg()
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, python "
          f"{platform.python_version()}, load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}; "
          f"best of {args.repeat}")
    print(f"command: maskgen {' '.join(ARGS)} --out a.svg --out a.png --out a.dxf --out a.gds\n")
    old, new = results["old"], results["new"]
    print(f"| stage | {revs['old']} wall s | {revs['old']} CPU s | {revs['new']} wall s | "
          f"{revs['new']} CPU s |")
    print("|---|---|---|---|---|")
    for name in old["stages"]["stages"]:
        o, n = old["stages"]["stages"][name], new["stages"]["stages"][name]
        print(f"| {name} | {o[0]:.2f} | {o[1]:.2f} | {n[0]:.2f} | {n[1]:.2f} |")
    oc, nc = old["command"], new["command"]
    print(f"| **whole command** | **{oc['wall']:.2f}** | {oc['cpu']:.2f} | **{nc['wall']:.2f}** | "
          f"{nc['cpu']:.2f} |")
    print(f"| whole command `--min-feature 10` | - | - | {relieved['wall']:.2f} | "
          f"{relieved['cpu']:.2f} |")
    print("\n| file | " + " | ".join(f"{revs[k]} kB" for k in ("old", "new")) + " |")
    print("|---|---|---|")
    for f in FORMATS:
        print(f"| a.{f} | {oc['sizes'][f] / 1e3:.0f} | {nc['sizes'][f] / 1e3:.0f} |")
    print("\nDXF of the small default masks (labels on: glyphs were written twice before):\n")
    print("| mask | " + " | ".join(f"{revs[k]} kB" for k in ("old", "new")) + " |")
    print("|---|---|---|")
    for name in dxf["old"]:
        print(f"| {name} | {dxf['old'][name] / 1e3:.0f} | {dxf['new'][name] / 1e3:.0f} |")
    for name, run in (("new", nc), ("new --min-feature 10", relieved)):
        if run["stderr"].strip():
            print(f"\n{name} stderr:\n" + run["stderr"].rstrip())


if __name__ == "__main__":
    main()
