"""Projector registration on a synthetic camera rig: true error vs stated uncertainty
(not collected by pytest).

Run:  python bench/registration_rig.py [--seeds N] [--no-append] [--cache DIR]
      (appends a dated section to bench/RESULTS.md unless --no-append; --cache keeps the
      rendered noise-free scenes, ~6 min of rendering on 2 cores, for reruns)

The rig (tests/projector/lens_rig.py): a LightCrafter 4500 profile (912 x 1140 diamond,
0.05 mm per column pitch, field 45.6 x 28.5 mm) registered by the true homography
sample mm -> projector px (20 px/mm, rotated 1.5 deg, slight perspective); a
2448 x 2048 camera (f = 4000 px, principal point (+14, -9) px off centre, tilted
5 / -3.5 / 2 deg, 40 px/mm) with lens distortion k1 = -0.08, k2 = 0.03 (or none);
photos with 6 x 6 supersampling, vignetting 30 % at the image corners, Gaussian blur
1.5 px, Gaussian noise 3 % of full scale, 8 bits.  A printed 9x6 target of 5 mm
squares lies in the sample plane; three tilted shots of it serve as lens targets.

For each configuration and noise seed: the true error |H_fit(H_true^-1(P)) - P| at the
projector field's four corners and centre P, against the stated 2 sigma there.
"""
from __future__ import annotations

import argparse
import datetime
import hashlib
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from maskgen.cli.main import cli  # noqa: E402  (imported first: a broken tree fails at once)
from maskgen.projector.checkerboard import Checkerboard, board_frame, projector_board  # noqa: E402
from maskgen.projector.devices import read_device  # noqa: E402
from maskgen.projector.register import Photo, register  # noqa: E402
from maskgen.projector.registration import (board_point_pairs, calibrate_geometry,  # noqa: E402
                                            target_camera_homography)
from tests.projector.conftest import perspective, projected_radiance, target_radiance  # noqa: E402
from tests.projector.lens_rig import (PinholeCamera, expose, frame_points, render_clean,  # noqa: E402
                                      rotation, true_error_px)

POSITIONS = ("centre", "top-left", "top-right", "bottom-left", "bottom-right")
#: Poses of the printed target for the lens: (rotation deg about x, y, z; origin mm).
LENS_POSES = (((18.0, 0.0, 8.0), (0.0, 3.0, 4.0)), ((0.0, -15.0, -8.0), (-1.0, 1.0, -3.0)),
              ((-12.0, 10.0, 20.0), (1.0, 1.5, -4.0)))
TARGET = Checkerboard(9, 6, 5.0)


def scenes(distorted: bool, cache: Path | None = None):
    """Clean (noise-free) photos of every scene, the grid and the true homography."""
    dev = read_device(ROOT / "templates" / "devices" / "lcr4500.toml")
    grid = dev.grid
    pw, ph = grid.plane_size
    mm_to_px = perspective(20.0, 1.5, (pw / 2 + 4.0, ph / 2 - 3.0), tilt=(2e-4, -1.5e-4))
    cam = PinholeCamera(distortion=(-0.08, 0.03, 0.0, 0.0, 0.0) if distorted else (0.0,) * 5)
    view = cam.view()
    boards = {pos: projector_board(grid, position=pos) for pos in POSITIONS}
    key = hashlib.sha256(repr((cam, mm_to_px.tolist(), LENS_POSES, TARGET, POSITIONS,
                               Path(render_clean.__code__.co_filename).read_bytes())).encode())
    path = None if cache is None else cache / f"scenes-{key.hexdigest()[:16]}.npz"
    if path is not None and path.exists():
        with np.load(path) as data:
            clean = {k: data[k] for k in data.files}
        return {"grid": grid, "mm_to_px": mm_to_px, "boards": boards, "clean": clean, "device": dev}
    t0 = time.perf_counter()
    clean = {"target": render_clean(target_radiance(TARGET.nx, TARGET.ny, TARGET.square), view)}
    for pos in POSITIONS:
        clean[pos] = render_clean(projected_radiance(grid, board_frame(grid, boards[pos]), mm_to_px), view)
    for k, (rot, origin) in enumerate(LENS_POSES):
        tilted = cam.view(board_rotation=rotation(*rot), board_origin=origin)
        clean[f"lens {k}"] = render_clean(target_radiance(TARGET.nx, TARGET.ny, TARGET.square), tilted)
    print(f"rendered {len(clean)} scenes ({'with' if distorted else 'no'} distortion) in "
          f"{time.perf_counter() - t0:.0f} s", flush=True)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, **clean)
    return {"grid": grid, "mm_to_px": mm_to_px, "boards": boards, "clean": clean, "device": dev}


def run_config(rig, positions, lens, seeds, *, lens_targets=0, old=False):
    """True errors (S, 5) and stated sigmas (S, 5) over seeds, and seconds per fit."""
    grid = rig["grid"]
    _, pts = frame_points(grid)
    errors, sigmas, times, models = [], [], [], set()
    for seed in range(seeds):
        shots = [(Photo(f"{p} {i}", expose(rig["clean"][p], seed=1000 * seed + i)), rig["boards"][p])
                 for i, p in enumerate(positions)]
        target = Photo("target", expose(rig["clean"]["target"], seed=1000 * seed + 99))
        extra = [Photo(f"lens {k}", expose(rig["clean"][f"lens {k}"], seed=1000 * seed + 50 + k))
                 for k in range(lens_targets)]
        t0 = time.perf_counter()
        if old:  # the registration before lens modelling: one target, one photo, no lens
            camera, _ = target_camera_homography(target.image, TARGET.nx, TARGET.ny, TARGET.square)
            mm, px = board_point_pairs(shots[0][0].image, shots[0][1], camera)
            _, fit = calibrate_geometry({}, [("board", mm, px)])
            matrix, sigma = fit.homography.matrix, np.full(5, np.nan)
            models.add("none (old)")
        else:
            res = register({}, grid.field_box, boards=shots, targets=[target], lens_targets=extra,
                           target_board=TARGET, lens=lens)
            matrix = res.calibration.homography.matrix
            sigma = np.array([p["sigma_px"] for p in res.uncertainty["points"]])
            models.add(res.calibration.camera_model["lens"]["model"])
        times.append(time.perf_counter() - t0)
        errors.append(true_error_px(matrix, rig["mm_to_px"], pts))
        sigmas.append(sigma)
    return np.array(errors), np.array(sigmas), float(np.mean(times)), "/".join(sorted(models))


def row(name, distorted, errors, sigmas, seconds, model):
    corner_err = errors[:, :4].max(axis=1)
    covered = errors <= 2 * sigmas
    ok = np.all(np.isfinite(sigmas))
    return (name, "yes" if distorted else "no", model, len(errors), f"{np.median(corner_err):.3f}",
            f"{corner_err.max():.3f}", f"{np.median(2 * sigmas[:, :4].max(axis=1)):.3f}" if ok else "-",
            f"{100 * covered[:, :4].mean():.0f}" if ok else "-",
            f"{100 * covered[:, 4].mean():.0f}" if ok else "-",
            f"{(errors**2).mean() / (sigmas**2).mean():.2f}" if ok else "-", f"{seconds:.1f}")


def cli_check(rig, seconds_out: list) -> str:
    """The three-position configuration through the real command, in a temporary folder."""
    from click.testing import CliRunner

    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            runner = CliRunner()
            args = ["projector", "calibrate", "--device", "lcr4500", "--target", "target.png",
                    "--target-square", "5", "--out", "g.json"]
            for i, pos in enumerate(("top-left", "bottom-right", "centre")):
                res = runner.invoke(cli, ["projector", "checkerboard", "--device", "lcr4500",
                                          "--position", pos, "--out", f"{pos}.png"])
                assert res.exit_code == 0, res.output
                Image.fromarray(expose(rig["clean"][pos], seed=7 + i)).save(f"shot-{pos}.png")
                args += ["--board", f"{pos}.png", "--photo", f"shot-{pos}.png"]
            Image.fromarray(expose(rig["clean"]["target"], seed=17)).save("target.png")
            t0 = time.perf_counter()
            res = runner.invoke(cli, args)
            seconds_out.append(time.perf_counter() - t0)
            assert res.exit_code == 0, res.output
            return res.output
        finally:
            os.chdir(cwd)


def table(head, rows):
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=12, help="noise seeds per configuration")
    parser.add_argument("--coverage-seeds", type=int, default=40, help="seeds for the one-photo rows")
    parser.add_argument("--no-append", action="store_true", help="print only")
    parser.add_argument("--cache", type=Path, default=None, help="folder for the rendered scenes")
    args = parser.parse_args()
    n, nc = args.seeds, args.coverage_seeds
    three = ["top-left", "bottom-right", "centre"]
    corners = ["top-left", "top-right", "bottom-left", "bottom-right", "centre"]
    rows = []
    cli_seconds: list = []
    cli_output = ""
    for distorted in (True, False):
        rig = scenes(distorted, args.cache)
        configs = [("1 photo, main before this change", ["centre"], "none", n, {"old": True}),
                   ("1 photo, --lens none", ["centre"], "none", n, {}),
                   ("1 photo", ["centre"], "auto", nc, {}),
                   ("3 shots of the centred board", ["centre"] * 3, "auto", n, {}),
                   ("3 positions (TL, BR, centre)", three, "auto", max(n, 20), {}),
                   ("5 positions (4 corners, centre)", corners, "auto", n, {}),
                   ("3 positions + 3 lens targets", three, "auto", n, {"lens_targets": 3})]
        if not distorted:
            configs = [c for c in configs if c[0] in ("1 photo, main before this change", "1 photo",
                                                      "3 positions (TL, BR, centre)")]
        for name, positions, lens, seeds, kw in configs:
            errors, sigmas, seconds, model = run_config(rig, positions, lens, seeds, **kw)
            rows.append(row(name, distorted, errors, sigmas, seconds, model))
            print(" | ".join(map(str, rows[-1])), flush=True)
        if distorted:
            cli_output = cli_check(rig, cli_seconds)
    head = ("photos", "distortion", "lens model", "seeds", "worst corner err px (median)",
            "worst corner err px (max)", "stated 2 sigma px (median of worst corner)",
            "corners within 2 sigma %", "centre within 2 sigma %", "mean err^2 / sigma^2",
            "s per fit")
    text = (f"\n## registration_rig ({datetime.date.today()}, {platform.machine()}, "
            f"{os.cpu_count()} cores, python {platform.python_version()})\n"
            f"Command: `python bench/registration_rig.py --seeds {n} --coverage-seeds {nc}`\n\n"
            "Synthetic rig (bench/registration_rig.py docstring): LightCrafter 4500 field, "
            "2448 x 2048 camera, f 4000 px, principal point off centre, tilted; lens distortion "
            "k1 -0.08, k2 0.03 (or none); blur 1.5 px, noise 3 %, vignetting 30 %, 8 bits; printed "
            "target 9x6 x 5 mm. True error = |H_fit(H_true^-1(P)) - P| at the projector field's "
            "four corners and centre, projector px (1 px = 50 um on the sample). 'auto' picks "
            "'radial' with one target pose, 'full' with four. Coverage: fraction of (seed, point) "
            "with true error <= the stated 2 sigma (sigma = RMS position error, sqrt of the "
            "covariance trace).\n\n"
            + table(head, rows)
            + f"\n\nThe three-position case through `maskgen projector calibrate` ({cli_seconds[0]:.1f} s, "
            "distorted rig, one seed):\n\n```\n" + cli_output.strip() + "\n```\n")
    print(text)
    if not args.no_append:
        with open(ROOT / "bench" / "RESULTS.md", "a", encoding="utf-8") as fh:
            fh.write(text)


if __name__ == "__main__":
    main()
