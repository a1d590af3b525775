"""Projector frames: registration accuracy vs photo noise/blur, render time vs resolution,
flat-field residual vs smoothing, and speed/memory of ``maskgen frames`` against a baseline
revision (not collected by pytest).

Run:  python bench/frames_tradeoff.py      (appends a dated section to bench/RESULTS.md)
      python bench/frames_tradeoff.py --sections speed [--old-rev e0c9e07] [--new-rev HEAD]

The speed section exports both revisions with ``git archive`` into a temporary folder and
runs every case in a fresh process per revision (bench/_frames_case.py, PYTHONPATH on the
export): the same command line, inputs made once by the old revision, best of
``--repeat`` runs for time, the peak resident memory of that run.

The synthetic rig is the tests' (tests/projector/conftest.py): a known perspective
homography sample mm -> projector px and mm -> camera px, photos rendered with 3 x 3
supersampling, Gaussian blur and Gaussian noise.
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
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from maskgen.cli.disk import load_calibration  # noqa: E402
from maskgen.patterns import cone  # noqa: E402
from maskgen.projector.checkerboard import board_frame, projector_board  # noqa: E402
from maskgen.projector.designs import from_layout, from_radial_profile  # noqa: E402
from maskgen.projector.devices import read_device  # noqa: E402
from maskgen.projector.flatfield import flat_correction, flat_from_photo  # noqa: E402
from maskgen.projector.frames import FrameOptions, render_frame  # noqa: E402
from maskgen.projector.geometry import Homography, apply_homography  # noqa: E402
from maskgen.projector.registration import (board_point_pairs, calibrate_geometry,  # noqa: E402
                                            target_camera_homography)
from tests.projector.conftest import (projected_radiance, render_camera, setup,  # noqa: E402
                                      target_radiance, vignette)


def registration_rows():
    rows = []
    for layout, size in (("orthogonal", (320, 240)), ("diamond", (320, 480))):
        dev, grid, mm_to_px, mm_to_cam = setup(layout, *size)
        board = projector_board(grid)
        frame = board_frame(grid, board)
        xs, ys = np.meshgrid(np.linspace(board.x0, board.x0 + board.size[0], 25),
                             np.linspace(board.y0, board.y0 + board.size[1], 25))
        probe_px = np.stack([xs, ys], -1).reshape(-1, 2)
        probe_mm = apply_homography(np.linalg.inv(mm_to_px), probe_px)
        for noise in (0.005, 0.02, 0.05):
            for blur in (0.5, 1.2, 2.5):
                t0 = time.perf_counter()
                try:
                    photo = render_camera(projected_radiance(grid, frame, mm_to_px), mm_to_cam,
                                          noise=noise, blur_px=blur, seed=1)
                    target = render_camera(target_radiance(9, 6, 2.5), mm_to_cam, noise=noise,
                                           blur_px=blur, seed=2)
                    camera, _ = target_camera_homography(target, 9, 6, 2.5)
                    mm, px = board_point_pairs(photo, board, camera)
                    _, fit = calibrate_geometry({}, [("board", mm, px)])
                    true = np.linalg.norm(fit.homography.to_px(probe_mm) - probe_px, axis=1).max()
                    rows.append((layout, noise, blur, f"{fit.rms_px:.3f}", f"{fit.rms_um:.1f}",
                                 f"{true:.3f}", f"{time.perf_counter() - t0:.2f}"))
                except Exception as exc:  # a failed detection is a result here
                    rows.append((layout, noise, blur, "-", "-", type(exc).__name__, "-"))
    return rows


def render_rows():
    cal = load_calibration("demo")[0]
    rows = []
    for name in ("lcr4500", "vialux-xga", "lcr6500", "generic-1080p", "generic-4k"):
        dev = read_device(ROOT / "templates" / "devices" / f"{name}.toml")
        h = Homography(dev.default_homography())
        fx0, fy0, fx1, fy1 = dev.grid.field_box
        side = 0.8 * min(fx1 - fx0, fy1 - fy0) * (dev.mm_per_px or 0.05)
        R = np.linspace(0.0, side / 2, 1001)
        grey = from_radial_profile(R, 20 + 90 * np.sin(R / R[-1] * 2.5) ** 2, radius=side / 2)
        for kind, design in (("on/off cone", from_layout(cone(lam_par=0.9, size=side / 1.5))),
                             ("grey disk", grey)):
            tracemalloc.start()
            t0 = time.perf_counter()
            frame = render_frame(design, dev.grid, h, cal.response, None, FrameOptions(bits=8))
            dt = time.perf_counter() - t0
            peak = tracemalloc.get_traced_memory()[1] / 2**20
            tracemalloc.stop()
            check = frame.checks.get("lit_area") or frame.checks["power"]
            rt = frame.checks["roundtrip"]["max_relative_error"]
            rows.append((name, f"{dev.width_px}x{dev.height_px}", dev.pixel_layout.value, kind,
                         f"{check['relative_error']:+.2e}", f"{100 * rt:.3f}", f"{dt:.2f}", f"{peak:.0f}"))
    return rows


def supersample_rows():
    """Per-mirror intensity (before quantisation) vs an 8 x 8 reference, and time."""
    cal = load_calibration("demo")[0]
    dev = read_device(ROOT / "templates" / "devices" / "lcr4500.toml")
    h = Homography(dev.default_homography())
    R = np.linspace(0.0, 10.0, 1001)
    design = from_radial_profile(R, 20 + 90 * np.sin(R * 0.8) ** 2, radius=10.0)
    ref = render_frame(design, dev.grid, h, cal.response, None, FrameOptions(supersample=8))
    inner = ref.coverage == 1.0
    rows = []
    for k in (1, 2, 3, 4, 6):
        t0 = time.perf_counter()
        frame = render_frame(design, dev.grid, h, cal.response, None, FrameOptions(supersample=k))
        dt = time.perf_counter() - t0
        diff = np.abs(frame.target_mw_cm2 - ref.target_mw_cm2)[inner].max() / ref.usable_max_mw_cm2
        rows.append((k, f"{100 * diff:.4f}", f"{100 * frame.checks['roundtrip']['max_relative_error']:.3f}",
                     f"{dt:.2f}"))
    return rows


def flat_rows():
    dev, grid, mm_to_px, mm_to_cam = setup("orthogonal", 320, 240)
    radiance, truth = vignette(grid, mm_to_px)
    c = grid.mirror_centres()
    pw, ph = grid.plane_size
    usable = (np.abs(c[..., 0] - pw / 2) < 0.3 * pw) & (np.abs(c[..., 1] - ph / 2) < 0.3 * ph)
    field = truth(c)
    rows = []
    for noise in (0.01, 0.03):
        photo = render_camera(radiance, mm_to_cam, noise=noise, seed=21, bits=16)
        for sigma in (0.0, 1.0, 2.0, 4.0, 8.0):
            flat = flat_from_photo(photo, grid, Homography(mm_to_px), mm_to_cam, smooth_px=sigma)
            corr = flat_correction(flat, grid, usable)
            out = field * corr.attenuation
            res = out[usable] / out[usable].mean() - 1
            before = field[usable] / field[usable].mean() - 1
            rows.append((noise, sigma, f"{100 * np.abs(before).max():.2f}",
                         f"{100 * np.abs(res).max():.3f}", f"{100 * corr.usable_fraction:.1f}"))
    return rows


#: The old-vs-new cases: (name, ``maskgen frames`` arguments; CONE, CAP, SEQUENCE are inputs,
#: ``NEW:`` marks an option only the new revision has).
SPEED_CASES = (
    ("1080p on/off, lcr6500 (8 bit-planes)", ["CONE", "--device", "lcr6500", "--exposure", "60"]),
    ("1080p on/off, generic-1080p (video)", ["CONE", "--device", "generic-1080p", "--exposure", "60"]),
    ("4K on/off, generic-4k", ["CONE", "--device", "generic-4k", "--exposure", "60"]),
    ("4K grey sphere cap, generic-4k", ["CAP", "--device", "generic-4k", "--exposure", "1200"]),
    ("  supersample 1", ["CAP", "--device", "generic-4k", "--exposure", "1200", "--supersample", "1"]),
    ("  supersample 6", ["CAP", "--device", "generic-4k", "--exposure", "1200", "--supersample", "6"]),
    ("lcr4500 diamond grey sphere cap", ["CAP", "--device", "lcr4500", "--exposure", "1200"]),
    ("lcr6500 grey cap, 4 bit-planes ordered", ["CAP", "--device", "lcr6500", "--exposure", "1200",
                                                "--bits", "4", "--dither", "ordered"]),
    ("lcr6500 grey cap, 1-bit ordered", ["CAP", "--device", "lcr6500", "--exposure", "1200",
                                         "--mode", "dither", "NEW:--allow-dose-error"]),
    ("lcr6500 grey cap, 1-bit diffusion", ["CAP", "--device", "lcr6500", "--exposure", "1200",
                                           "--mode", "dither", "--dither", "diffusion",
                                           "NEW:--allow-dose-error"]),
    ("4K three-shape sequence, generic-4k", ["SEQUENCE", "--device", "generic-4k", "--mode", "grey"]),
)


def _export(rev: str, into: Path) -> Path:
    """``git archive`` of ``rev`` unpacked into ``into`` (no worktree, nothing in .git)."""
    into.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def _run_case(tree: Path, args: list[str], work: Path) -> dict:
    work.mkdir(parents=True, exist_ok=True)
    result = work / "result.json"
    env = {**os.environ, "PYTHONPATH": str(tree)}
    # through /usr/bin/time, a small process: a child forked from this (large) one would
    # start with this one's resident size in its ru_maxrss
    launcher = ["/usr/bin/time", "-f", "%M", "-o", str(work / "time_kb")] \
        if Path("/usr/bin/time").exists() else []
    proc = subprocess.run([*launcher, sys.executable, str(ROOT / "bench" / "_frames_case.py"),
                           str(result), *args, "--out", str(work / "out"), "--force"], cwd=work,
                          env=env, capture_output=True, text=True)
    if not result.exists():
        return {"exit": proc.returncode, "error": (proc.stderr.strip().splitlines() or ["?"])[-1]}
    out = json.loads(result.read_text())
    if out["exit"] != 0:
        out["error"] = (proc.stderr.strip().splitlines() or ["?"])[-1]
        return out
    manifest = json.loads((work / "out" / "manifest.json").read_text())
    out["checks"] = [s["checks"] for s in manifest["steps"]]
    out["frames"] = [str(work / "out" / f["file"]) for f in manifest["frames"]]
    return out


def _checks_text(checks: list[dict]) -> str:
    """``lit area / power error, round-trip max (% of usable max)`` per step."""
    parts = []
    for c in checks:
        err = (c.get("lit_area") or c["power"])["relative_error"]
        rt = c["roundtrip"]["max_relative_error"]
        parts.append(f"{err:+.1e} / {'-' if rt is None else f'{100 * rt:.3f}'}")
    return "; ".join(parts)


def _frames_compare(old: list[str], new: list[str]) -> str:
    from PIL import Image

    if len(old) != len(new):
        return f"{len(old)} vs {len(new)} images"
    differ, worst = 0, 0
    for a, b in zip(old, new):
        x, y = (np.asarray(Image.open(f)).astype(np.int32) for f in (a, b))
        if x.shape != y.shape:
            return "image sizes differ"
        d = np.abs(x - y)
        differ += int(np.count_nonzero(d.reshape(d.shape[0], d.shape[1], -1).any(axis=-1)))
        worst = max(worst, int(d.max()))
    return "identical" if differ == 0 else f"{differ} px differ (max {worst})"


def speed_rows(old_rev: str, new_rev: str, repeat: int):
    """Both revisions on every case; ``(rows, notes)``."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="frames-bench-") as tmp:
        tmp = Path(tmp)
        trees = {"old": _export(old_rev, tmp / "old"), "new": _export(new_rev, tmp / "new")}
        inputs = tmp / "inputs"
        inputs.mkdir()
        subprocess.run([sys.executable, "-m", "maskgen", "disk", "sphere", "--radius", "10",
                        "--curvature-radius", "12", "--calibration", "demo", "--out",
                        str(inputs / "cap.png"), "--report"], check=True, capture_output=True,
                       env={**os.environ, "PYTHONPATH": str(trees["old"])})
        names = {"CONE": str(trees["old"] / "templates" / "cone.toml"), "CAP": str(inputs / "cap.png"),
                 "SEQUENCE": str(trees["old"] / "templates" / "sequences" / "three-shapes.toml")}
        for i, (name, args) in enumerate(SPEED_CASES):
            best = {}
            for which, tree in trees.items():
                argv = ["frames", *[names.get(a, a) for a in args if not a.startswith("NEW:")],
                        *[a[4:] for a in args if a.startswith("NEW:") and which == "new"]]
                runs = [_run_case(tree, argv, tmp / f"case{i}" / f"{which}{r}") for r in range(repeat)]
                ok = [r for r in runs if r["exit"] == 0]
                best[which] = min(ok, key=lambda r: r["render_s"] + r["pack_s"]) if ok else runs[0]
            o, n = best["old"], best["new"]
            if o["exit"] or n["exit"]:
                rows.append((name, *(["-"] * 8), f"old: {o.get('error', 'ok')}; new: {n.get('error', 'ok')}"))
                continue
            to, tn = o["render_s"] + o["pack_s"], n["render_s"] + n["pack_s"]
            co, cn = (r["render_cpu_s"] + r["pack_cpu_s"] for r in (o, n))
            rows.append((name, f"{to:.2f}", f"{tn:.2f}", f"{to / tn:.1f}", f"{co:.2f} / {cn:.2f}",
                         f"{o['peak_rss_mb']:.0f}",
                         f"{n['peak_rss_mb']:.0f}",
                         f"{o['rss_at_first_frame_mb']:.0f} / {n['rss_at_first_frame_mb']:.0f}",
                         f"{_checks_text(o['checks'])} -> {_checks_text(n['checks'])}",
                         _frames_compare(o["frames"], n["frames"])))
    return rows


#: Functions whose traced memory the 'memory' section records: (module, attribute, label).
MEMORY_STAGES = (
    ("maskgen.projector.frames", "warp", "warp (coverage, grey means)"),
    ("maskgen.projector.frames", "_grey_means", "  grey means"),
    ("maskgen.projector.frames", "finish", "finish (flat field, levels, checks)"),
    ("maskgen.projector.dose", "LevelModel.fraction", "  LevelModel.fraction (response)"),
    ("maskgen.projector.frames", "quantise", "  quantise"),
    ("maskgen.projector.dose", "LevelModel.intensity", "  LevelModel.intensity (delivered)"),
    ("maskgen.projector.frames", "area_check", "  area_check"),
    ("maskgen.projector.frames", "roundtrip_check", "  roundtrip_check"),
    ("maskgen.projector.frames", "_embedded", "embed in the full grid"),
    ("maskgen.projector.dose", "step_doses", "dose check (all steps)"),
    ("maskgen.projector.manifest", "pack_images", "PNG packing"),
)


def memory_rows():
    """Traced memory per stage of ``maskgen frames`` on the 4K grey cap (this process)."""
    import importlib

    from maskgen.cli.main import cli

    rows, patched, open_peaks = [], [], []  # open_peaks: the peak so far of each running stage

    def lift():  # carry the traced peak since the last reset into every running stage
        peak = tracemalloc.get_traced_memory()[1]
        open_peaks[:] = [max(p, peak) for p in open_peaks]

    def wrap(label, fn, generator=False):
        def run(*a, **k):
            lift()
            before = tracemalloc.get_traced_memory()[0]
            tracemalloc.reset_peak()
            open_peaks.append(before)
            try:
                out = fn(*a, **k)
                if generator:
                    out = list(out)
            finally:
                lift()
                peak = open_peaks.pop()
            now = tracemalloc.get_traced_memory()[0]
            rows.append((label, f"{before / 2**20:.0f}", f"{peak / 2**20:.0f}",
                         f"{(peak - before) / 2**20:.0f}", f"{now / 2**20:.0f}"))
            return iter(out) if generator else out
        return run

    for module, name, label in MEMORY_STAGES:
        owner = importlib.import_module(module)
        path = name.split(".")
        holder = getattr(owner, path[0]) if len(path) == 2 else owner
        original = getattr(holder, path[-1])
        patched.append((holder, path[-1], original))
        setattr(holder, path[-1], wrap(label, original, generator=name == "pack_images"))
    with tempfile.TemporaryDirectory(prefix="frames-memory-") as tmp:
        cap = Path(tmp) / "cap.png"
        try:
            cli.main(["disk", "sphere", "--radius", "10", "--curvature-radius", "12", "--calibration",
                      "demo", "--out", str(cap), "--report"], prog_name="maskgen")
        except SystemExit:
            pass
        tracemalloc.start()
        try:
            cli.main(["frames", str(cap), "--device", "generic-4k", "--exposure", "1200", "--out",
                      str(Path(tmp) / "out")], prog_name="maskgen")
        except SystemExit:
            pass
        finally:
            tracemalloc.stop()
            for holder, name, original in patched:
                setattr(holder, name, original)
    return rows


def table(head, rows):
    cols = len(head)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * cols]
    lines += ["| " + " | ".join(str(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sections", default="registration,render,supersample,flat,speed,memory",
                        help="comma-separated: registration, render, supersample, flat, speed, memory")
    parser.add_argument("--old-rev", default="e0c9e07", help="baseline revision for 'speed'")
    parser.add_argument("--new-rev", default="HEAD", help="revision measured against it")
    parser.add_argument("--repeat", type=int, default=2, help="runs per case and revision (best time)")
    parser.add_argument("--dry-run", action="store_true", help="print only; do not append to RESULTS.md")
    opts = parser.parse_args()
    sections = set(opts.sections.split(","))
    command = "python bench/frames_tradeoff.py" + ("" if len(sections) == 6 else
                                                   f" --sections {opts.sections}")
    if "speed" in sections and (opts.old_rev, opts.new_rev, opts.repeat) != ("e0c9e07", "HEAD", 2):
        command += f" --old-rev {opts.old_rev} --new-rev {opts.new_rev} --repeat {opts.repeat}"
    revs = {r: subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", r], check=True,
                              capture_output=True, text=True).stdout.strip()
            for r in (opts.old_rev, opts.new_rev)}
    text = (f"\n## frames_tradeoff ({datetime.date.today()}, {platform.machine()}, "
            f"{os.cpu_count()} cores, python {platform.python_version()})\n"
            f"Command: `{command}`\n\n")
    if sections & {"registration", "render", "supersample", "flat"}:
        text += ("Synthetic rig of tests/projector/conftest.py (perspective homographies, 640 x 480 "
                 "camera, 9x6 boards; printed target 2.5 mm squares).\n\n")
    if "registration" in sections:
        text += ("Registration vs photo noise (fraction of full scale) and blur (camera px): RMS "
                 "reprojection error reported by the fit, and the true error (max over the board area "
                 "of |H_fit - H_true|), projector px.\n\n"
                 + table(("layout", "noise", "blur px", "rms px", "rms um", "true max px", "time s"),
                         registration_rows()) + "\n\n")
    if "render" in sections:
        text += ("Render time vs device resolution (profile scale; design 80 % of the short side; "
                 "demo calibration, 8 bit, supersample 3): lit-area (on/off) or power (grey) error, "
                 "round-trip max error (% of usable max), time, traced peak memory.\n\n"
                 + table(("device", "native", "layout", "design", "area/power err", "round trip %",
                          "time s", "peak MiB"), render_rows()) + "\n\n")
    if "supersample" in sections:
        text += ("Grey-scale supersampling on the LightCrafter 4500 (10 mm disk): max per-mirror "
                 "intensity difference from 8 x 8 points before quantisation, and the round-trip max "
                 "after 8-bit quantisation (% of usable max), time.\n\n"
                 + table(("points per side", "vs 8x8 %", "round trip %", "time s"), supersample_rows())
                 + "\n\n")
    if "flat" in sections:
        text += ("Flat-field correction of a 35 % vignette vs smoothing sigma (projector px), over "
                 "the central 60 % of the field: max non-uniformity before and after (%), usable "
                 "fraction of full scale (%).\n\n"
                 + table(("photo noise", "sigma px", "before %", "after %", "usable %"), flat_rows())
                 + "\n\n")
    if "speed" in sections:
        load0 = os.getloadavg()[0]
        text += (f"`maskgen frames` speed and memory, old = {revs[opts.old_rev]} vs new = "
                 f"{revs[opts.new_rev]}, in the same run (`git archive` of each; a fresh process "
                 f"per case and revision, best of {opts.repeat}). Inputs: templates/cone.toml "
                 "(on/off, no calibration: linear in both), the sphere cap of `maskgen disk sphere "
                 "--radius 10 --curvature-radius 12 --calibration demo --report` (grey, demo "
                 "calibration), templates/sequences/three-shapes.toml. s = wall time of the "
                 "rendering (prepare_step: warp, levels, checks) + PNG packing, without Python "
                 "start-up, imports, design loading and file writes, best of the runs; CPU s = the "
                 "same run's process CPU time (less sensitive to other load on the machine); MB = the process's peak resident "
                 "memory (ru_maxrss), imports included; 'MB at 1st frame' = each process's "
                 "peak before its first frame (imports, design, device), old / new. Checks per "
                 "step: lit-area "
                 "or power relative error / round-trip max (% of usable max), old -> new. DMD "
                 "pattern modes (lcr4500, lcr6500) changed dose physics between the two "
                 "revisions (linear in on-time, issue 8 item 1), so their grey levels differ by "
                 "design; video devices and on/off frames without calibration keep the same "
                 "physics.\n\n"
                 + table(("case", "old s", "new s", "x faster", "CPU s old / new", "old MB", "new MB",
                          "MB at 1st frame", "checks old -> new", "frames old vs new"),
                         speed_rows(opts.old_rev, opts.new_rev, opts.repeat))
                 + f"\n\nLoad average (1 min) at the start and end of this section: {load0:.2f}, "
                   f"{os.getloadavg()[0]:.2f}.\n")
    if "memory" in sections:
        text += ("\nWhere the memory of a 4K grey frame goes (`maskgen frames cap.png --device "
                 "generic-4k --exposure 1200`, the sphere cap above, in this process): Python-traced "
                 "allocations (tracemalloc, MiB) when each stage starts, its peak, the peak's rise "
                 "over the start, and what is left when it returns; nested stages are indented and "
                 "listed as they return. The design's window is 1632 x 1632 mirrors (20.3 MiB per "
                 "float64 array). The full-grid arrays of the embedding are zero-filled and only "
                 "their window's pages are ever resident, but tracemalloc counts them whole "
                 "(63.3 MiB per float64 4K array).\n\n"
                 + table(("stage", "in MiB", "peak MiB", "rise MiB", "out MiB"), memory_rows()) + "\n")
    print(text)
    if not opts.dry_run:
        with open(Path(__file__).with_name("RESULTS.md"), "a") as fh:
            fh.write(text)


if __name__ == "__main__":
    main()
