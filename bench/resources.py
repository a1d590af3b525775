"""Memory estimates (maskgen.resources) against the measured peak, per command.

Every case runs ``python -m maskgen ...`` in a fresh subprocess with
``MASKGEN_RESOURCE_LOG`` pointing at a file, so each ``resources.require`` the command
makes records its estimate (resident memory then + what the step adds); the child's
peak resident memory is its ``VmHWM`` at exit (see :data:`CHILD`).  The table shows the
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
    ("calibrate projector 1e5 rows", "calibrate projector grey1e5.csv --out c.json"),
    # commands bounded by their ranges (no step large enough to estimate): the peak at the caps
    ("cone", "cone --lambda 0.8 --size 20 --out p.svg --out p.png"),
    ("anticone", "anticone --lambda 0.8 --size 20 --out p.svg"),
    ("bistrip 10,000 teeth (the cap)", "bistrip --height 10 --pitch 0.001 --out p.svg --force"),
    ("build array template", "build array --out p.svg --force"),
    ("snap 10,000 teeth (the cap)", "snap --input curve.csv --tooth 0.0025 --out p.svg --force"),
    ("snap 1e5-row curve CSV", "snap --input big.csv --tooth 0.01 --out p.svg --force"),
    ("snap 1e6-row curve CSV", "snap --input big1e6.csv --tooth 0.01 --out p.svg --force"),
    ("templates", "templates"),
    ("spiral 64 arms (the cap)", "spiral --arms 64 --radius 10 --out p.svg --force"),
    ("design bump (defaults)", "design bump --size 20 --calibration demo --out p.png --force"),
    ("design bump 0.5 mm mesh, report, error map, 1200 dpi",
     "design bump --size 20 --calibration demo --mesh-size 0.5 --max-iter 4 --dpi 1200 "
     "--out p.png --report --error-map --force"),
    ("design 16-bit PNG target 1000 x 1000 px", "design hmap.png --height-scale 2 --size 20 "
     "--calibration demo --max-iter 10 --out p.png --force"),
    # projector frames: designs that fill most of the field, so the whole-grid estimate binds
    ("frames 3-step sequence, LCR4500 bit-planes",
     "frames {T}/sequences/three-shapes.toml --out fr --force"),
    ("frames LCR4500 dithered cone", "frames {T}/cone.toml --device lcr4500 --mode dither --exposure 60 "
     "--set size=26 --out fr --force"),
    ("frames 4K on/off cone", "frames {T}/cone.toml --device generic-4k --exposure 60 --set size=26 "
     "--out fr --force"),
    ("frames 4K on/off, full field", "frames {T}/bistrip.toml --device generic-4k --exposure 60 "
     "--set width=46 --set height=26 --out fr --force"),
    ("frames 4K grey disk", "frames {T}/disk/fig5a-ii-sphere.toml --device generic-4k --exposure 1200 "
     "--set radius=13 --set curvature_radius=9.1 --out fr --force"),
    ("frames 4096^2 grey disk, 78 % of the field", "frames {T}/disk/fig5a-ii-sphere.toml --device sq.toml "
     "--exposure 1200 --set radius=25 --set curvature_radius=17.5 --out fr --force"),
    ("frames 4K 3-step full-field sequence, grey", "frames seq4k.toml --out fr --force"),
    ("frames 4K-DMD 3-step sequence, 8 bit-planes", "frames seqdmd.toml --out fr --force"),
    ("frames 4K-DMD 3-step sequence, dithered", "frames seqdmd.toml --mode dither --out fr --force"),
    ("frames 8K on/off cone", "frames {T}/cone.toml --device dev8k.toml --exposure 60 --set size=26 "
     "--out fr --force"),
    ("projector checkerboard 8K", "projector checkerboard --device dev8k.toml --out b.png --force"),
    ("projector calibrate, 3 RGB photos of 5.9 Mpx", "projector calibrate --device cam.toml --board "
     "board.png --photo shot.png --photo shot2.png --target target.png --target-square 2.5 --out g.json --force"),
]


ROOT = Path(__file__).resolve().parents[1]
#: An 8K orthogonal video projector with the 4K profile's field (MAX_MIRRORS' size).
DEV8K = """name = "bench 8K"
width_px = 7680
height_px = 4320
pixel_layout = "orthogonal"
pitch_um = 5.4
bit_depths = [8]
packing = "grey"
max_exposure_us = 3600000000
min_exposure_us = 16667
frame_rate_hz = 60.0
mm_per_px = 0.00625
"""

#: Three designs that fill the 4K field (a 46 x 26 mm strip, a 26 mm grey disk, a strip).
SEQ4K = """device = "generic-4k"
calibration = "demo"
mode = "grey"
[[step]]
name = "a"
design = "{T}/bistrip.toml"
set = {{ width = 46.0, height = 26.0 }}
exposure_s = 60.0
wait_s = 10.0
[[step]]
name = "b"
design = "{T}/disk/fig5a-ii-sphere.toml"
set = {{ radius = 13.0, curvature_radius = 9.1 }}
exposure_s = 1200.0
reset_s = 5.0
[[step]]
name = "c"
design = "{T}/bistrip.toml"
set = {{ width = 46.0, height = 26.0, lambda = 0.7 }}
exposure_s = 60.0
"""


def _prepare_projector(folder: Path) -> None:
    """Device profiles (8K, 4096^2, a 4K DMD) and sequences; synthetic camera photos (tests/projector/conftest's
    rig, rendered at 640 x 480 and enlarged to 2800 x 2100 px) of a board (twice) and a target."""
    import numpy as np
    from PIL import Image

    sys.path.insert(0, str(ROOT))
    from tests.cli.test_projector_cli import write_profile
    from tests.projector.conftest import projected_radiance, render_camera, setup, target_radiance

    (folder / "dev8k.toml").write_text(DEV8K)
    (folder / "sq.toml").write_text(DEV8K.replace("bench 8K", "bench 4096 square")
                                    .replace("7680", "4096").replace("4320", "4096")
                                    .replace("0.00625", "0.0125"))
    (folder / "dmd4k.toml").write_text(DEV8K.replace("bench 8K", "bench 4K DMD")
                                       .replace("7680", "3840").replace("4320", "2160")
                                       .replace("0.00625", "0.0125").replace('"grey"', '"rgb24"')
                                       .replace("[8]", "[1, 2, 3, 4, 5, 6, 7, 8]")
                                       .replace("16667", "235").replace("3600000000", "2000000"))
    (folder / "seq4k.toml").write_text(SEQ4K.format(T=ROOT / "templates"))
    (folder / "seqdmd.toml").write_text(SEQ4K.format(T=ROOT / "templates").replace(
        '"generic-4k"', '"dmd4k.toml"').replace('"grey"', '"bitplanes"'))
    dev, grid, mm_to_px, mm_to_cam = setup("orthogonal", 320, 240)
    write_profile(folder / "cam.toml", 320, 240, "orthogonal")
    subprocess.run([sys.executable, "-m", "maskgen", "projector", "checkerboard", "--device", "cam.toml",
                    "--out", "board.png"], cwd=folder, check=True, capture_output=True)
    frame = np.asarray(Image.open(folder / "board.png"))
    radiance = projected_radiance(grid, frame, mm_to_px)
    shots = [render_camera(radiance, mm_to_cam, noise=0.02, seed=seed) for seed in (3, 5)]
    target = render_camera(target_radiance(9, 6, 2.5), mm_to_cam, noise=0.02, seed=4)
    for name, img in (("shot.png", shots[0]), ("shot2.png", shots[1]), ("target.png", target)):
        big = Image.fromarray(img).convert("RGB")  # 640 x 480 -> 2800 x 2100, RGB
        big.resize((2800, big.height * 2800 // big.width), Image.BICUBIC).save(folder / name)


def _prepare(folder: Path) -> None:
    """Inputs the check, calibrate, snap and projector cases read."""
    import numpy as np

    _prepare_projector(folder)
    t = np.linspace(0, 1, 2000)
    np.savetxt(folder / "curve.csv", np.column_stack([20 * t - 10, 3 * np.sin(6 * t)]),
               delimiter=",", fmt="%.6f")
    from PIL import Image

    yy, xx = np.mgrid[-1:1:1000j, -1:1:1000j]
    bump = (65535 * np.exp(-4 * (xx ** 2 + yy ** 2))).astype(np.uint16)
    Image.fromarray(bump).save(folder / "hmap.png", dpi=(1270, 1270))  # 20 mm square
    t = np.linspace(0, 1, 100_000)
    np.savetxt(folder / "big.csv", np.column_stack([20 * t - 10, 3 * np.sin(6 * t)]),
               delimiter=",", fmt="%.6f")
    t = np.linspace(0, 1, 1_000_000)
    np.savetxt(folder / "big1e6.csv", np.column_stack([20 * t - 10, 3 * np.sin(6 * t)]),
               delimiter=",", fmt="%.6f")

    subprocess.run([sys.executable, "-m", "maskgen", "array", "--nx", "100", "--ny", "100",
                    "--out", "a100.svg", "--out", "a100.dxf"], cwd=folder, check=True,
                   capture_output=True)
    rng = np.random.default_rng(0)
    intensity = np.sort(rng.uniform(0, 20, 100_000))
    lam = 1 - 0.3 * intensity / (intensity + 5) + rng.normal(0, 0.002, intensity.size)
    with open(folder / "rows1e5.csv", "w") as fh:
        fh.write("intensity_mw_cm2,lambda_par\n")
        np.savetxt(fh, np.column_stack([intensity, lam]), delimiter=",", fmt="%.6f")
    grey = rng.integers(0, 256, 100_000)
    power = 130 * (grey / 255) ** 2.2 + 0.1 + rng.normal(0, 0.2, grey.size)
    with open(folder / "grey1e5.csv", "w") as fh:
        fh.write("grey,intensity_mw_cm2\n")
        np.savetxt(fh, np.column_stack([grey, np.abs(power)]), delimiter=",", fmt=["%d", "%.5f"])


#: The child: ``python -m maskgen ARGS`` that writes its peak resident memory (``VmHWM``,
#: kB) at exit.  ``ru_maxrss`` from ``wait4`` is not used: Linux carries the high-water
#: mark of the forked copy of this (larger) process across ``exec``, so every command
#: seemed to peak at least at this process's size.
CHILD = """import atexit, runpy, sys
out = sys.argv[1]
def hwm():
    for line in open('/proc/self/status'):
        if line.startswith('VmHWM:'):
            open(out, 'w').write(line.split()[1])
atexit.register(hwm)
sys.argv = ['maskgen', *sys.argv[2:]]
runpy.run_module('maskgen', run_name='__main__', alter_sys=True)
"""


def run_case(args: str, folder: Path) -> dict:
    log = folder / "estimates.jsonl"
    log.unlink(missing_ok=True)
    for p in folder.glob("[dargp].*"):
        p.unlink()
    for p in folder.glob("c.json"):
        p.unlink()
    env = {**os.environ, "MASKGEN_RESOURCE_LOG": str(log)}
    start = time.perf_counter()
    argv = args.replace("{T}", str(ROOT / "templates")).split()
    hwm = folder / "hwm.txt"
    hwm.unlink(missing_ok=True)
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(hwm), *argv], cwd=folder, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    err = proc.stderr.read().decode().strip().splitlines()
    peak = int(hwm.read_text()) * 1024 if hwm.exists() else usage.ru_maxrss * 1024
    records = [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []
    top = max(records, key=lambda r: r["estimate_bytes"]) if records else None
    return {"peak": peak, "wall": wall, "code": os.waitstatus_to_exitcode(status),
            "estimate": top["estimate_bytes"] if top else None, "step": top["step"] if top else "-",
            "last": err[-1] if err else ""}


#: Commands whose memory is bounded by their ranges (caps on teeth, cells, pixels) rather
#: than estimated: the table shows their peak at the cap, not an estimate/peak ratio.
BOUNDED = {"cone", "anticone", "bistrip 10,000 teeth (the cap)", "build array template",
           "snap 10,000 teeth (the cap)", "templates", "spiral 64 arms (the cap)"}


def table(rows) -> str:
    lines = ["| command | largest estimated step | estimate MiB | measured peak MiB | "
             "estimate / peak | s | exit |", "|---|---|---|---|---|---|---|"]
    for label, args, r in rows:
        if label in BOUNDED:
            lines.append(f"| {label} | (bounded by its ranges: no step to estimate) | - | "
                         f"{r['peak'] / 2**20:.0f} | - | {r['wall']:.1f} | {r['code']} |")
            continue
        est = r["estimate"]
        ratio = f"{est / r['peak']:.2f}" if est else "-"
        lines.append(f"| {label} | {r['step']} | {est / 2**20:.0f} | {r['peak'] / 2**20:.0f} | "
                     f"{ratio} | {r['wall']:.1f} | {r['code']} |" if est else
                     f"| {label} | - | - | {r['peak'] / 2**20:.0f} | - | {r['wall']:.1f} | {r['code']} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", default="", help="run the cases whose label contains this text")
    only = parser.parse_args().only
    rows = []
    with tempfile.TemporaryDirectory(prefix="maskgen-bench-resources-") as tmp:
        folder = Path(tmp)
        _prepare(folder)
        for label, args in CASES:
            if only not in label:
                continue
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
          "child's VmHWM at exit (its own peak resident memory; the ru_maxrss of earlier runs "
          "included the forked copy of the bench process). Commands (prefixed `maskgen`): "
          + "; ".join(f"{label}: `{args}`" for label, args, _ in rows)
          + f". Load average at the end {load:.1f} (a shared machine: times are not comparable "
          "across runs, memory is).\n")
    print(table(rows))


if __name__ == "__main__":
    main()
