"""``maskgen projector checkerboard|calibrate``: register the projector to the sample plane."""
from __future__ import annotations

import io
import json
import math
import os
from pathlib import Path

import click
import numpy as np
from PIL import Image, PngImagePlugin

from maskgen.errors import FileFormatError
from maskgen.fileio import atomic_write, check_writable
from maskgen.projector.images import read_image  # noqa: F401  (used below; kept importable here)

BOARD_KIND = "maskgen-projector-checkerboard"


from maskgen.projector.devices import devices_folder, resolve_device  # noqa: E402, F401


def parse_corners(text: str, option: str = "--corners") -> tuple[int, int]:
    """``NXxNY`` -> ``(nx, ny)``; the ranges are the board's to check."""
    try:
        nx, ny = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise click.UsageError(f"{option} {text!r} must be NXxNY (inner corners), e.g. 9x6") from None
    return nx, ny


def parse_offset(text: str) -> tuple[int, int]:
    """``DX,DY`` whole projector px -> ``(dx, dy)``."""
    try:
        dx, dy = (int(v) for v in text.split(","))
    except ValueError:
        raise click.UsageError(f"--offset {text!r} must be DX,DY in whole projector px, e.g. "
                               "-40,25") from None
    return dx, dy


def check_positive(option: str, value: float | None, unit: str, minimum: float = 0.0) -> None:
    """One-line refusal of a non-finite number, or one not above ``minimum``."""
    if value is not None and not (math.isfinite(value) and value > minimum):
        raise click.UsageError(f"{option}={value!r} must be a number > {minimum:g} {unit}")


def device_id(device) -> dict:
    return {"name": device.name, "width_px": device.width_px, "height_px": device.height_px,
            "pixel_layout": device.pixel_layout.value, "profile": device.source,
            "profile_sha256": device.sha256}


@click.group(help="""Register a projector to the sample plane with a camera.

\b
Workflow (camera and sample fixed throughout; docs/registration.md):
  maskgen projector checkerboard --device lcr4500 --position top-left --out tl.png
  maskgen projector checkerboard --device lcr4500 --position bottom-right --out br.png
  (project each board and photograph it; photograph a printed target lying
   where the sheet goes, and a few tilted shots of it for the lens)
  maskgen projector calibrate --device lcr4500 --board tl.png --photo tl.jpg \\
      --board br.png --photo br.jpg --target target.png --target-square 5 \\
      --lens-target tilt1.png --lens-target tilt2.png --out geometry.json
  maskgen frames design.toml --device lcr4500 --geometry geometry.json --exposure 60""")
def projector():
    pass




@projector.command(help="""Write the checkerboard frame to project (native pixels, 8-bit grey).

The board has at least one square of lit margin; its corner positions
(projector-plane px) are stored in the PNG's metadata for 'maskgen projector calibrate
--board'. On diamond DMDs the squares are square on the sample (twice as many rows as
columns).

One centred board (the default) leaves the field's corners to extrapolation. Boards at
several --position values (photographed one by one, camera fixed) cover the field;
at a corner the default board spans two thirds of the field, so four corner boards
overlap in the middle. --offset shifts a board further.

\b
Examples:
  maskgen projector checkerboard --device lcr4500 --out board.png
  maskgen projector checkerboard --device lcr4500 --position top-left --out tl.png
  maskgen projector checkerboard --device lcr4500 --square 40 --offset -20,10 --out b.png""")
@click.option("--device", required=True, help="Device profile: a name in templates/devices or a .toml path.")
@click.option("--corners", default="9x6", show_default=True,
              help="Inner corners NXxNY, one even and one odd, each 3..100.")
@click.option("--square", "square_px", type=float, default=None,
              help="Square side, projector px (column pitches), >= 4. [default: largest that fits]")
@click.option("--position", type=click.Choice(["centre", "top-left", "top-right", "bottom-left",
                                               "bottom-right"]),
              default="centre", show_default=True, help="Where the board sits in the field.")
@click.option("--offset", default="0,0", show_default=True,
              help="Further shift DX,DY, whole projector px (X right, Y down).")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Output PNG.")
@click.option("--force", is_flag=True, help="Overwrite an existing file.")
def checkerboard(device, corners, square_px, position, offset, out, force):
    from maskgen import __version__
    from maskgen.projector.checkerboard import board_frame, projector_board

    check_positive("--square", square_px, "px", 0.0)
    nx, ny = parse_corners(corners)
    dx, dy = parse_offset(offset)
    out = check_writable(out, force)
    dev = resolve_device(device)
    board = projector_board(dev.grid, nx, ny, square_px, position=position, offset_px=(dx, dy))
    from maskgen.resources import BOARD_BYTES_PER_MIRROR, require

    require(f"a {dev.width_px} x {dev.height_px} px checkerboard frame",
            BOARD_BYTES_PER_MIRROR * dev.width_px * dev.height_px,
            "use a device profile with fewer pixels")
    frame = board_frame(dev.grid, board)
    meta = {"kind": BOARD_KIND, "maskgen_version": __version__, "device": device_id(dev),
            "board_px": board.describe(), "corners_px": board.corners().tolist(),
            "position": position, "offset_px": [dx, dy],
            "frame": "native grid, 255 = lit; corners in projector-plane px"}
    info = PngImagePlugin.PngInfo()
    info.add_itxt("maskgen", json.dumps(meta))
    buf = io.BytesIO()
    Image.fromarray(frame, "L").save(buf, format="PNG", pnginfo=info)
    atomic_write(out, buf.getvalue(), force=force)
    click.echo(f"wrote {out} ({dev.width_px} x {dev.height_px} px, {nx}x{ny} corners, "
               f"{board.square:g} px squares at {board.x0:g}, {board.y0:g} px)")


def read_board(path: str, device):
    """The :class:`Checkerboard` stored in a frame written by ``checkerboard``."""
    from maskgen.projector.checkerboard import Checkerboard

    if not Path(path).exists():
        raise FileFormatError(f"--board {path}: no such file")
    try:
        with Image.open(path) as image:
            text = image.info.get("maskgen")
    except (OSError, ValueError) as exc:
        raise FileFormatError(f"--board {path}: not a readable image ({exc})") from None
    try:
        meta = json.loads(text) if text else {}
    except json.JSONDecodeError:
        meta = {}
    if not isinstance(meta, dict) or meta.get("kind") != BOARD_KIND:
        raise FileFormatError(f"--board {path}: not a checkerboard frame written by "
                              "'maskgen projector checkerboard'")
    dev = meta.get("device", {})
    if (dev.get("width_px"), dev.get("height_px"), dev.get("pixel_layout")) != \
            (device.width_px, device.height_px, device.pixel_layout.value):
        raise FileFormatError(f"--board {path} was made for {dev.get('name')!r} "
                              f"({dev.get('width_px')} x {dev.get('height_px')}), not {device.name}")
    try:
        b = meta["board_px"]
        return Checkerboard(int(b["nx"]), int(b["ny"]), float(b["square"]), float(b["x0"]),
                            float(b["y0"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise FileFormatError(f"--board {path}: malformed board metadata ({exc})") from None


def pair_boards(boards: tuple, photos: tuple) -> list[tuple[str, str]]:
    """``(board, photo)`` pairs: one board for every photo, or one board per photo in order."""
    if not photos:
        raise click.UsageError("--board needs --photo (a camera photo of the projected board)")
    if not boards:
        raise click.UsageError("--photo needs --board (the frame that was projected)")
    if len(boards) == 1:
        return [(boards[0], p) for p in photos]
    if len(boards) != len(photos):
        raise click.UsageError(f"{len(boards)} --board and {len(photos)} --photo: give one --board "
                               "for all photos (repeat shots) or one --board per --photo, in order")
    return list(zip(boards, photos))


@projector.command(help="""Fit the homography sample mm -> projector px and write a calibration JSON.

\b
Sources of point pairs (either or both):
  --photo: camera photos of projected --board frames. One --board for all photos:
  repeat shots of that board (averaged). One --board per --photo, in order: boards
  at several positions (see 'checkerboard --position'), which cover the field's
  corners. The camera and the sample must not move between any of the shots.
  --points: a CSV x_mm,y_mm,X_px,Y_px (sample mm <-> projector px).

\b
Placing the camera in the sample plane (with --photo, exactly one of):
  --target: photos of a printed checkerboard (--target-corners, --target-square mm)
  lying where the sheet goes; repeat shots of it, unmoved, are averaged. Its corner
  grid's centre is the sample origin, x along its corner rows away from the black
  corner square, y up.
  --camera-mm-per-px: a camera looking straight down; origin at the image centre.

\b
The lens (--lens):
  --lens-target adds photos of the same printed target in other poses (tilted,
  moved around the view) for OpenCV's calibrateCamera. auto (default): 'full'
  (fx, fy, cx, cy, k1, k2, p1, p2) with 3 or more distinct target poses, else
  'radial' (k1, k2 about the image centre, square pixels; with one pose the focal
  length is fixed at a nominal value: a flat view cannot tell it from distance).
  'none' models no distortion. The distortion is then refined with all photos,
  projected boards included; what was fitted and fixed is printed and stored.

\b
Output: RANSAC (--ransac) rejects outliers among all pairs; the reprojection error
(px and um) and the predicted error of the registration at the field's four corners
and centre (1 sigma / 2 sigma, projector px and um on the sample, from the fit's
covariance) are printed and stored in the JSON with the camera and lens model.
Exit 1 (nothing written) if the fit fails its checks; 2 for bad input. Method and
workflow: docs/registration.md.

\b
Example:
  maskgen projector calibrate --device lcr4500 --board tl.png --photo tl.jpg \\
      --board br.png --photo br.jpg --board c.png --photo c.jpg \\
      --target target.png --target-square 5 --out geometry.json""")
@click.option("--device", required=True, help="Device profile: a name in templates/devices or a .toml path.")
@click.option("--board", "boards", multiple=True, type=click.Path(dir_okay=False),
              help="A frame from 'maskgen projector checkerboard' that was projected (repeatable).")
@click.option("--photo", "photos", multiple=True, type=click.Path(dir_okay=False),
              help="Camera photo of a projected board (repeatable).")
@click.option("--target", "targets", multiple=True, type=click.Path(dir_okay=False),
              help="Photo of the printed target lying where the sheet goes (repeatable: same pose).")
@click.option("--lens-target", "lens_targets", multiple=True, type=click.Path(dir_okay=False),
              help="Photo of the printed target in another pose, for the lens (repeatable).")
@click.option("--target-corners", default="9x6", show_default=True, help="Inner corners of the target.")
@click.option("--target-square", "target_square_mm", type=float, default=None,
              help="Square side of the printed target, mm (> 0).")
@click.option("--camera-mm-per-px", type=float, default=None,
              help="Known camera scale instead of a target, mm per camera px (> 0).")
@click.option("--points", type=click.Path(dir_okay=False), default=None,
              help="CSV of point pairs x_mm,y_mm,X_px,Y_px (projector-plane px).")
@click.option("--lens", type=click.Choice(["auto", "none", "radial", "full"]), default="auto",
              show_default=True, help="Lens distortion model (see above).")
@click.option("--ransac", "ransac_px", type=float, default=2.0, show_default=True,
              help="RANSAC inlier threshold, projector px (> 0).")
@click.option("--mirrored", is_flag=True, help="The camera sees the projected image mirrored.")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Calibration JSON.")
@click.option("--force", is_flag=True, help="Overwrite an existing file.")
@click.pass_context
def calibrate(ctx, device, boards, photos, targets, lens_targets, target_corners, target_square_mm,
              camera_mm_per_px, points, lens, ransac_px, mirrored, out, force):
    from maskgen.projector import registration as reg
    from maskgen.projector.checkerboard import Checkerboard
    from maskgen.projector.register import Photo, register

    check_positive("--ransac", ransac_px, "px")
    check_positive("--target-square", target_square_mm, "mm")
    check_positive("--camera-mm-per-px", camera_mm_per_px, "mm per px")
    tx, ty = parse_corners(target_corners, "--target-corners")
    if (targets or lens_targets) and not photos:
        raise click.UsageError("--target and --lens-target place the camera for --photo: give "
                               "--photo (with --board) too")
    if camera_mm_per_px is not None and not photos:
        raise click.UsageError("--camera-mm-per-px places the camera for --photo: give --photo "
                               "(with --board) too")
    if boards or photos:
        pairs_bp = pair_boards(boards, photos)
        if not targets and camera_mm_per_px is None:
            raise click.UsageError("--photo needs --target (with --target-square) or "
                                   "--camera-mm-per-px, to place the camera in the sample plane")
        if targets and camera_mm_per_px is not None:
            raise click.UsageError("give --target or --camera-mm-per-px, not both")
        if (targets or lens_targets) and target_square_mm is None:
            raise click.UsageError("--target needs --target-square (printed square side, mm)")
    else:
        pairs_bp = []
    out = check_writable(out, force)
    dev = resolve_device(device)
    target_board = Checkerboard(tx, ty, float(target_square_mm)) if target_square_mm else None
    from maskgen.projector.images import require_images

    require_images([p for _, p in pairs_bp] + list(targets) + list(lens_targets))
    board_cache: dict = {}
    shots = []
    for board_png, photo in pairs_bp:
        if board_png not in board_cache:
            board_cache[board_png] = read_board(board_png, dev)
        shots.append((Photo(f"--photo {photo}", read_image(photo, "--photo")), board_cache[board_png]))
    target_photos = [Photo(f"--target {t}", read_image(t, "--target")) for t in targets]
    lens_photos = [Photo(f"--lens-target {t}", read_image(t, "--lens-target")) for t in lens_targets]
    user = []
    if points is not None:
        if not Path(points).exists():
            raise FileFormatError(f"--points {points}: no such file")
        try:
            text = Path(points).read_text(encoding="utf-8-sig")
        except (OSError, UnicodeDecodeError) as exc:
            raise FileFormatError(f"--points {points}: not a readable text file ({exc})") from None
        mm, px = reg.parse_point_pairs(text, points)
        user.append((f"points {Path(points).name}", mm, px))
    if not shots and not user:
        raise click.UsageError("give --photo (with --board and --target or --camera-mm-per-px) "
                               "and/or --points")
    refs = [os.path.relpath(Path(p).resolve(), out.resolve().parent) for _, p in pairs_bp]
    result = register(device_id(dev), dev.grid.field_box, boards=shots, targets=target_photos,
                      lens_targets=lens_photos, target_board=target_board,
                      camera_mm_per_px=camera_mm_per_px, pairs=user, lens=lens,
                      ransac_px=ransac_px, mirrored=mirrored, photo_refs=refs)
    _report(result)
    if not result.success:
        click.echo(f"maskgen: error: calibration failed: {result.message}; nothing written", err=True)
        ctx.exit(1)
    atomic_write(out, result.calibration.dumps(), force=force)
    click.echo(f"wrote {out} (projector geometry)")


def _report(result) -> None:
    """The calibration's figures, a few lines."""
    cal, fit = result.calibration, result.fit
    model = cal.camera_model or {}
    if model.get("method") == "printed target":
        click.echo(f"camera: printed target, {model['shots']} shot(s), corner residual "
                   f"{model['rms_px']:.3f} camera px RMS")
    lens = model.get("lens")
    if lens:
        if lens.get("model") == "none":
            click.echo("lens: none (no distortion modelled)")
        else:
            from maskgen.projector.camera import DISTORTION_NAMES

            coeff = dict(zip(DISTORTION_NAMES, cal.camera.lens.distortion))
            k = cal.camera.lens.camera_matrix
            fixed = ", ".join(f"{n}={v:.6g}" for n, v in lens.get("fixed", {}).items())
            terms = " ".join(f"{n}={coeff[n]:.5g}" for n in lens.get("refined_by_joint_fit", []))
            click.echo(f"lens: {lens['model']} from {lens.get('poses', 0)} target pose(s): {terms}, "
                       f"f={k[0, 0]:.1f} px (calibrateCamera fitted {', '.join(lens.get('fitted', []))}"
                       + (f"; fixed {fixed}" if fixed else "") + ")")
    if cal.camera is not None:
        boards = model.get("boards", {})
        rms = result.joint.rms
        click.echo(f"boards: {boards.get('shots')} photo(s) at {boards.get('positions')} position(s); "
                   "joint fit RMS " + ", ".join(f"{k} {v:.3f}" for k, v in rms.items() if k != "pairs")
                   + " camera px")
    click.echo(f"homography sample mm -> projector px from {fit.n_points} points "
               f"({fit.n_inliers} inliers)")
    click.echo(f"reprojection error: RMS {fit.rms_px:.3f} px ({fit.rms_um:.2f} um), "
               f"max {fit.max_px:.3f} px ({fit.max_um:.2f} um)")
    unc = result.uncertainty
    if unc is None:
        click.echo("predicted error: unknown (the points leave no residual degree of freedom; "
                   "give more than 4 pairs)")
        return
    click.echo("predicted error of the registration (1 sigma / 2 sigma):")
    for row in unc["points"]:
        click.echo(f"  {row['point']:<12} {row['sigma_px']:.3f} / {row['two_sigma_px']:.3f} px   "
                   f"{row['sigma_um']:.2f} / {row['two_sigma_um']:.2f} um")
