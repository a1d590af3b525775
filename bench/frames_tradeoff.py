"""Projector frames: registration accuracy vs photo noise/blur, render time vs resolution,
flat-field residual vs smoothing (not collected by pytest).

Run:  python bench/frames_tradeoff.py      (appends a dated section to bench/RESULTS.md)

The synthetic rig is the tests' (tests/projector/conftest.py): a known perspective
homography sample mm -> projector px and mm -> camera px, photos rendered with 3 x 3
supersampling, Gaussian blur and Gaussian noise.
"""
from __future__ import annotations

import datetime
import platform
import sys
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


def table(head, rows):
    cols = len(head)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * cols]
    lines += ["| " + " | ".join(str(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)


def main() -> None:
    text = (f"\n## frames_tradeoff ({datetime.date.today()}, {platform.machine()}, "
            f"{platform.platform()}, python {platform.python_version()})\n"
            "Synthetic rig of tests/projector/conftest.py (perspective homographies, 640 x 480 camera, "
            "9x6 boards; printed target 2.5 mm squares).\n\n"
            "Registration vs photo noise (fraction of full scale) and blur (camera px): RMS "
            "reprojection error reported by the fit, and the true error (max over the board area "
            "of |H_fit - H_true|), projector px.\n\n"
            + table(("layout", "noise", "blur px", "rms px", "rms um", "true max px", "time s"),
                    registration_rows())
            + "\n\nRender time vs device resolution (profile scale; design 80 % of the short side; "
              "demo calibration, 8 bit, supersample 3): lit-area (on/off) or power (grey) error, "
              "round-trip max error (% of usable max), time, traced peak memory.\n\n"
            + table(("device", "native", "layout", "design", "area/power err", "round trip %",
                     "time s", "peak MiB"), render_rows())
            + "\n\nGrey-scale supersampling on the LightCrafter 4500 (10 mm disk): max per-mirror "
              "intensity difference from 8 x 8 points before quantisation, and the round-trip max "
              "after 8-bit quantisation (% of usable max), time.\n\n"
            + table(("points per side", "vs 8x8 %", "round trip %", "time s"), supersample_rows())
            + "\n\nFlat-field correction of a 35 % vignette vs smoothing sigma (projector px), over "
              "the central 60 % of the field: max non-uniformity before and after (%), usable "
              "fraction of full scale (%).\n\n"
            + table(("photo noise", "sigma px", "before %", "after %", "usable %"), flat_rows())
            + "\n")
    print(text)
    with open(Path(__file__).with_name("RESULTS.md"), "a") as fh:
        fh.write(text)


if __name__ == "__main__":
    main()
