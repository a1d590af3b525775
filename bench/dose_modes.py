"""Delivered dose vs design, per device and projector mode, from an independent unpacking
of the frames maskgen writes (not collected by pytest).

Run:  python bench/dose_modes.py      (appends a dated section to bench/RESULTS.md)

The design is issue 8's sphere cap: ``maskgen disk sphere --radius 10
--curvature-radius 12 --calibration demo --report``, exposed 1200 s.  For each case
``maskgen frames`` is run as a user runs it (a subprocess), then the PNG frames are
decoded here from the manifest alone (bit positions, channels, exposures,
repetitions); each mirror's dose is computed linearly in on-time for DMD pattern modes
(eq. (1) of docs/dose.md) or through the measured table for video frames, and compared
with the sidecar's I(R) x 1200 s at the mirror's centre, over whole mirrors at least
2 px inside the rim.  "old physics" renders the same design with the video table
applied to pattern levels, as maskgen did before issue 8, and decodes it the same way.
"""
from __future__ import annotations

import datetime
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from maskgen.calibration import fit_projector, loads, read_projector_csv  # noqa: E402

DEMO = loads((ROOT / "maskgen" / "data" / "demo_calibration.json").read_bytes())
EXPOSURE_S = 1200.0


def maskgen(*args, cwd):
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "maskgen", *map(str, args)], cwd=cwd,
                         capture_output=True, text=True)
    return res, time.perf_counter() - t0


def mirror_centres_mm(shape, H, diamond):
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    if diamond:   # odd rows offset half a column; row pitch half the column pitch
        x, y = cols + 0.5 + 0.5 * (rows % 2), 0.5 * rows + 0.5
    else:
        x, y = cols + 0.5, rows + 0.5
    p = np.stack([x, y, np.ones_like(x)], axis=-1) @ np.linalg.inv(H).T
    return p[..., 0] / p[..., 2], p[..., 1] / p[..., 2]


def decode_fraction(folder: Path, manifest: dict):
    """On-time fraction per mirror (pattern modes) or grey level (video), from the files."""
    block = next(b for b in manifest["schedule"] if b["kind"] == "exposure")
    total = sum(p["exposure_us"] for p in block["patterns"])
    acc = None
    grey_levels = None
    for p in block["patterns"]:
        img = Image.open(folder / p["frame"])
        ch = p["channel"]
        if ch == "grey":
            grey_levels = np.asarray(img).astype(float)
            continue
        if ch == "1-bit":
            plane = np.asarray(img.convert("1")).astype(float)
        else:
            rgb = np.asarray(img.convert("RGB")).astype(np.int64)
            idx = {"R": 0, "G": 1, "B": 2}
            if ":" in ch:              # an 8-bit pattern "G7:G0": time-weighted, linear
                plane = rgb[..., idx[ch[0]]] / 255.0
            else:                      # a bit-plane "G3"
                plane = ((rgb[..., idx[ch[0]]] >> int(ch[1:])) & 1).astype(float)
        acc = plane * p["exposure_us"] if acc is None else acc + plane * p["exposure_us"]
    t_total_s = block["repetitions"] * total * 1e-6
    return (grey_levels, None, t_total_s) if grey_levels is not None else (None, acc / total, t_total_s)


def deviation(dose, H, diamond, report, tile=0):
    """Per-mirror delivered/design - 1; dithered frames averaged over ``tile`` x ``tile`` mirrors."""
    from scipy.ndimage import uniform_filter

    R = np.asarray(report["profile"]["R_mm"])
    I = np.asarray(report["profile"]["intensity_mw_cm2"])
    x, y = mirror_centres_mm(dose.shape, H, diamond)
    r = np.hypot(x, y)
    px_mm = 1.0 / np.sqrt(abs(np.linalg.det(H[:2, :2])) / (2.0 if diamond else 1.0))
    want_field = np.where(r < 10.0, np.interp(r, R, I), 0.0) * EXPOSURE_S
    if tile:
        dose, want_field = (uniform_filter(a, tile, mode="nearest") for a in (dose, want_field))
    inside = r < 10.0 - (2.5 + tile) * px_mm
    want = want_field[inside]
    ok = want > DEMO.response.intensity_range_mw_cm2[0] * EXPOSURE_S * 1.01
    d = dose[inside][ok] / want[ok] - 1.0
    a = np.abs(d)
    return float(np.median(d)), float(np.median(a)), float(np.percentile(a, 95)), int(d.size)


def case(work: Path, name, device, extra, table=DEMO.response):
    out = work / name
    res, dt = maskgen("frames", work / "cap.png", "--device", device, "--exposure", EXPOSURE_S,
                      "--out", out, "--force", "--allow-dose-error", *extra, cwd=work)
    if res.returncode != 0:
        return (name, device, " ".join(map(str, extra)), "failed: " + res.stderr.strip()[:80],
                "", "", "", "", f"{dt:.2f}")
    manifest = json.loads((out / "manifest.json").read_text())
    step = manifest["steps"][0]
    warp = next(s for s in step["pipeline"] if s["stage"] == "warp")
    H = np.asarray(warp["homography_mm_to_px"])
    diamond = warp["pixel_layout"] == "diamond"
    levels, frac, t_s = decode_fraction(out, manifest)
    lo, hi = table.intensity_range_mw_cm2
    if levels is not None:   # video: the measured table, level 0 = black
        g_lo, g_hi = table.grey_range(8)
        dose = np.where(levels > 0, table.intensity(np.clip(levels, g_lo, g_hi), 8), lo) * t_s
    elif step["pipeline"][2].get("linear_in_on_time", True):
        dose = (lo + (hi - lo) * frac) * t_s
    else:                    # a pattern-measured table, used as measured
        g_lo, g_hi = table.grey_range(16)
        dose = np.where(frac > 0, table.intensity(np.clip(frac * 65535, g_lo, g_hi), 16), lo) * t_s
    report = json.loads((work / "cap.json").read_text())
    tile = 8 if any(str(e) in ("ordered", "diffusion", "dither") for e in extra) else 0
    med, med_abs, p95, n = deviation(dose, H, diamond, report, tile)
    own = step["checks"]["dose"]["delivered_over_design"]
    return (name, device, " ".join(map(str, extra)) or "(defaults)", step["pipeline"][2]["model"],
            f"{100 * med:+.2f}", f"{100 * med_abs:.2f}", f"{100 * p95:.2f}",
            f"{100 * own['median_abs']:.2f} / {100 * own['p95_abs']:.2f}", f"{dt:.2f}")


def old_physics(work: Path):
    """The pre-issue-8 pipeline: the video table applied to bit-plane levels (lcr6500)."""
    from maskgen.cli.frames import load_design
    from maskgen.projector.devices import read_device
    from maskgen.projector.dose import FrameMode, level_model
    from maskgen.projector.frames import FrameOptions, render_frame
    from maskgen.projector.geometry import Homography

    design, _ = load_design(str(work / "cap.png"), {})
    dev = read_device(ROOT / "templates" / "devices" / "lcr6500.toml")
    H = dev.default_homography()
    frame = render_frame(design, dev.grid, Homography(H), DEMO.response, None, FrameOptions(bits=8),
                         levels=level_model(DEMO.response, FrameMode.VIDEO, 8))
    lo, hi = DEMO.response.intensity_range_mw_cm2
    dose = (lo + (hi - lo) * frame.levels / 255.0) * EXPOSURE_S   # what the DMD delivers
    med, med_abs, p95, n = deviation(dose, np.asarray(H), False, json.loads((work / "cap.json").read_text()))
    return ("old physics", "lcr6500", "video table on bit-planes", "measured (video) table on "
            "pattern levels", f"{100 * med:+.2f}", f"{100 * med_abs:.2f}", f"{100 * p95:.2f}", "-", "-")


def main():
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        res, _ = maskgen("disk", "sphere", "--radius", 10, "--curvature-radius", 12, "--calibration",
                         "demo", "--out", work / "cap.png", "--report", cwd=work)
        assert res.returncode == 0, res.stderr
        patterns = fit_projector(read_projector_csv(ROOT / "templates" / "data" / "demo_projector.csv"),
                                 measured_in="patterns")
        res, _ = maskgen("calibrate", "material", ROOT / "templates" / "data" / "demo_material.csv",
                         "--out", work / "pcal.json", cwd=work)
        res, _ = maskgen("calibrate", "projector", ROOT / "templates" / "data" / "demo_projector.csv",
                         "--measured-in", "patterns", "--out", work / "pcal.json", cwd=work)
        # the shipped Vialux profile's 0.02 mm/px field (20 x 15 mm) is too small for the
        # 20 mm cap: the same device at 0.03 mm/px
        profile = (ROOT / "templates" / "devices" / "vialux-xga.toml").read_text()
        (work / "vialux-30um.toml").write_text(profile.replace("mm_per_px = 0.02 ", "mm_per_px = 0.03 "))
        rows = [old_physics(work)]
        for name, device, extra in (
                ("bit-planes 8", "lcr6500", ()),
                ("8-bit patterns", "lcr6500", ("--mode", "grey")),
                ("bit-planes 7", "lcr6500", ("--bits", 7)),
                ("bit-planes 6", "lcr6500", ("--bits", 6)),
                ("bit-planes 6 ordered", "lcr6500", ("--bits", 6, "--dither", "ordered")),
                ("dither 1-bit", "lcr6500", ("--mode", "dither")),
                ("diamond bit-planes 8", "lcr4500", ()),
                ("ALP bit-planes 8 (1-bit PNGs)", str(work / "vialux-30um.toml"), ()),
                ("video 8-bit", "generic-1080p", ())):
            rows.append(case(work, name, device, extra))
        rows.append(case(work, "pattern table, bit-planes 8", "lcr6500",
                         ("--calibration", work / "pcal.json"), table=patterns))
    rows = [tuple(str(c).replace(str(work) + "/", "") for c in r) for r in rows]
    head = ("case", "device", "options", "level model", "median %", "|.| median %", "|.| p95 %",
            "maskgen's check (|.| median / p95 %)", "frames s")
    lines = [f"## dose_modes ({datetime.date.today()}, {platform.machine()}, 2 cores, "
             f"python {platform.python_version()})",
             "Sphere cap (R 10 mm, curvature radius 12 mm, demo calibration), 1200 s; delivered/design - 1 "
             "per mirror from an independent decoding of the written frames, whole mirrors 2 px "
             "inside the rim; dithered rows compare 8 x 8-mirror averages (as maskgen's check does). "
             "Command: `python bench/dose_modes.py`.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(map(str, r)) + " |" for r in rows]
    text = "\n".join(lines) + "\n"
    print(text)
    with open(ROOT / "bench" / "RESULTS.md", "a", encoding="utf-8") as fh:
        fh.write("\n" + text)


if __name__ == "__main__":
    main()
