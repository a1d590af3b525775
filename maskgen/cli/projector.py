"""``maskgen projector checkerboard|calibrate``: register the projector to the sample plane."""
from __future__ import annotations

import io
import json
import os
from pathlib import Path

import click
import numpy as np
from PIL import Image, PngImagePlugin

from maskgen.errors import FileFormatError
from maskgen.fileio import atomic_write, check_writable

BOARD_KIND = "maskgen-projector-checkerboard"


def devices_folder() -> Path:
    """Where named profiles live: ``templates/devices`` of a source checkout when maskgen
    runs from one, else the copies shipped inside the package (``maskgen/data/devices``,
    kept identical to the templates by a test)."""
    import maskgen

    checkout = Path(maskgen.__file__).resolve().parents[1] / "templates" / "devices"
    if checkout.is_dir():
        return checkout
    return Path(maskgen.__file__).resolve().parent / "data" / "devices"


def resolve_device(text: str):
    """A :class:`~maskgen.projector.devices.Device` from a profile name or a TOML path."""
    from maskgen.projector.devices import DeviceError, read_device

    path = Path(text)
    if path.suffix == ".toml" or path.exists() or os.sep in text or "/" in text:
        return read_device(path)
    candidate = devices_folder() / f"{text}.toml"
    if candidate.exists():
        return read_device(candidate)
    known = sorted(p.stem for p in devices_folder().glob("*.toml"))
    raise DeviceError(f"device {text!r} is neither a profile in templates/devices "
                      f"({', '.join(known) or 'none found'}) nor a .toml file")


def read_image(path: str | Path, what: str) -> np.ndarray:
    """An image file as an array (grey, RGB or 16-bit), with one-line errors."""
    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"{what} {path}: no such file")
    try:
        with Image.open(path) as image:
            image.load()
            if image.mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                return np.asarray(image, dtype=np.float64)
            return np.asarray(image.convert("RGB" if image.mode in ("RGB", "RGBA", "P") else "L"))
    except (OSError, ValueError) as exc:
        raise FileFormatError(f"{what} {path}: not a readable image ({exc})") from None


def parse_corners(text: str) -> tuple[int, int]:
    try:
        nx, ny = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise click.UsageError(f"--corners {text!r} must be NXxNY, e.g. 9x6") from None
    return nx, ny


def device_id(device) -> dict:
    return {"name": device.name, "width_px": device.width_px, "height_px": device.height_px,
            "pixel_layout": device.pixel_layout.value, "profile": device.source,
            "profile_sha256": device.sha256}


@click.group(help="""Register a projector to the sample plane with a camera.

\b
Workflow:
  maskgen projector checkerboard --device lcr4500 --out board.png
  (project board.png; photograph it, and a printed target lying where the sheet goes)
  maskgen projector calibrate --device lcr4500 --board board.png --photo shot.png \\
      --target target.png --target-square 2.5 --out geometry.json
  maskgen frames design.toml --device lcr4500 --geometry geometry.json --exposure 60""")
def projector():
    pass


@projector.command(help="""Write the checkerboard frame to project (native pixels, 8-bit grey).

The board is centred with a lit margin; its corner positions (projector-plane px)
are stored in the PNG's metadata for 'maskgen projector calibrate --board'. On diamond
DMDs the squares are square on the sample (twice as many rows as columns).

\b
Example:
  maskgen projector checkerboard --device lcr4500 --corners 9x6 --out board.png""")
@click.option("--device", required=True, help="Device profile: a name in templates/devices or a .toml path.")
@click.option("--corners", default="9x6", show_default=True,
              help="Inner corners NXxNY, one even and one odd.")
@click.option("--square", "square_px", type=float, default=None,
              help="Square side, projector px (column pitches). [default: largest that fits]")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Output PNG.")
@click.option("--force", is_flag=True, help="Overwrite an existing file.")
def checkerboard(device, corners, square_px, out, force):
    from maskgen import __version__
    from maskgen.projector.checkerboard import board_frame, projector_board

    out = check_writable(out, force)
    dev = resolve_device(device)
    nx, ny = parse_corners(corners)
    board = projector_board(dev.grid, nx, ny, square_px)
    frame = board_frame(dev.grid, board)
    meta = {"kind": BOARD_KIND, "maskgen_version": __version__, "device": device_id(dev),
            "board_px": board.describe(), "corners_px": board.corners().tolist(),
            "frame": "native grid, 255 = lit; corners in projector-plane px"}
    info = PngImagePlugin.PngInfo()
    info.add_itxt("maskgen", json.dumps(meta))
    buf = io.BytesIO()
    Image.fromarray(frame, "L").save(buf, format="PNG", pnginfo=info)
    atomic_write(out, buf.getvalue(), force=force)
    click.echo(f"wrote {out} ({dev.width_px} x {dev.height_px} px, {nx}x{ny} corners, "
               f"{board.square:g} px squares)")


def read_board(path: str, device):
    """The :class:`Checkerboard` stored in a frame written by ``checkerboard``."""
    from maskgen.projector.checkerboard import Checkerboard

    if not Path(path).exists():
        raise FileFormatError(f"--board {path}: no such file")
    with Image.open(path) as image:
        text = image.info.get("maskgen")
    try:
        meta = json.loads(text) if text else {}
    except json.JSONDecodeError:
        meta = {}
    if meta.get("kind") != BOARD_KIND:
        raise FileFormatError(f"--board {path}: not a checkerboard frame written by "
                              "'maskgen projector checkerboard'")
    dev = meta.get("device", {})
    if (dev.get("width_px"), dev.get("height_px"), dev.get("pixel_layout")) != \
            (device.width_px, device.height_px, device.pixel_layout.value):
        raise FileFormatError(f"--board {path} was made for {dev.get('name')!r} "
                              f"({dev.get('width_px')} x {dev.get('height_px')}), not {device.name}")
    b = meta["board_px"]
    return Checkerboard(int(b["nx"]), int(b["ny"]), float(b["square"]), float(b["x0"]), float(b["y0"]))


@projector.command(help="""Fit the homography sample mm -> projector px and write a calibration JSON.

Sources of point pairs (either or both):
  --photo: a camera photo of the projected --board frame, with the camera's view of
  the sample plane from --target (a photo, same camera pose, of a printed checkerboard
  of --target-square mm lying where the sheet goes; its corner grid's centre is the
  sample origin) or from --camera-mm-per-px (a camera looking straight down; origin
  at the image centre); --points: a CSV x_mm,y_mm,X_px,Y_px. RANSAC rejects outliers;
  the reprojection error is reported in px and um.

\b
Example:
  maskgen projector calibrate --device lcr4500 --board board.png --photo shot.png \\
      --target target.png --target-square 2.5 --out geometry.json""")
@click.option("--device", required=True, help="Device profile: a name in templates/devices or a .toml path.")
@click.option("--board", "board_png", type=click.Path(dir_okay=False), default=None,
              help="The frame from 'maskgen projector checkerboard' that was projected.")
@click.option("--photo", type=click.Path(dir_okay=False), default=None,
              help="Camera photo of the projected checkerboard.")
@click.option("--target", type=click.Path(dir_okay=False), default=None,
              help="Camera photo of a printed checkerboard in the sample plane.")
@click.option("--target-corners", default="9x6", show_default=True, help="Inner corners of the target.")
@click.option("--target-square", "target_square_mm", type=float, default=None,
              help="Square side of the printed target, mm.")
@click.option("--camera-mm-per-px", type=float, default=None,
              help="Known camera scale instead of a target, mm per camera px.")
@click.option("--points", type=click.Path(dir_okay=False), default=None,
              help="CSV of point pairs x_mm,y_mm,X_px,Y_px (projector-plane px).")
@click.option("--ransac", "ransac_px", type=float, default=2.0, show_default=True,
              help="RANSAC inlier threshold, projector px.")
@click.option("--mirrored", is_flag=True, help="The camera sees the projected image mirrored.")
@click.option("--out", required=True, type=click.Path(dir_okay=False), help="Calibration JSON.")
@click.option("--force", is_flag=True, help="Overwrite an existing file.")
def calibrate(device, board_png, photo, target, target_corners, target_square_mm, camera_mm_per_px,
              points, ransac_px, mirrored, out, force):
    from maskgen.errors import GeometryError
    from maskgen.projector import registration as reg

    out = check_writable(out, force)
    dev = resolve_device(device)
    pairs, camera, camera_size, camera_model, photo_ref = [], None, None, None, None
    if photo is not None:
        if board_png is None:
            raise click.UsageError("--photo needs --board (the frame that was projected)")
        if (target is None) == (camera_mm_per_px is None):
            raise click.UsageError("--photo needs exactly one of --target (with --target-square) "
                                   "and --camera-mm-per-px, to place the camera in the sample plane")
        board = read_board(board_png, dev)
        shot = read_image(photo, "--photo")
        camera_size = (int(shot.shape[1]), int(shot.shape[0]))
        if target is not None:
            if target_square_mm is None:
                raise click.UsageError("--target needs --target-square (printed square side, mm)")
            tx, ty = parse_corners(target_corners)
            target_img = read_image(target, "--target")
            if target_img.shape[:2] != shot.shape[:2]:
                raise FileFormatError(f"--target {target} is {target_img.shape[1]} x "
                                      f"{target_img.shape[0]} px but --photo is {camera_size[0]} x "
                                      f"{camera_size[1]}; both must come from the same camera")
            camera, camera_model = reg.target_camera_homography(target_img, tx, ty, target_square_mm,
                                                                source=f"--target {target}")
        else:
            camera, camera_model = reg.scale_camera_homography(camera_mm_per_px, *camera_size)
        mm, px = reg.board_point_pairs(shot, board, camera, mirrored=mirrored, source=f"--photo {photo}")
        pairs.append(("checkerboard photo", mm, px))
        photo_ref = os.path.relpath(Path(photo).resolve(), out.resolve().parent)
    if points is not None:
        if not Path(points).exists():
            raise FileFormatError(f"--points {points}: no such file")
        mm, px = reg.parse_point_pairs(Path(points).read_text(encoding="utf-8-sig"), points)
        pairs.append((f"points {Path(points).name}", mm, px))
    if not pairs:
        raise click.UsageError("give --photo (with --board and --target or --camera-mm-per-px) "
                               "and/or --points")
    calibration, fit = reg.calibrate_geometry(device_id(dev), pairs, ransac_px=ransac_px,
                                              camera=camera, camera_size_px=camera_size,
                                              camera_model=camera_model, photo=photo_ref)
    if not fit.success:
        raise GeometryError(f"calibration failed: {fit.message}; nothing written")
    atomic_write(out, calibration.dumps(), force=force)
    if camera_model is not None and "rms_px" in camera_model:
        click.echo(f"camera: printed target found, corner residual {camera_model['rms_px']:.3f} camera px")
    click.echo(f"homography sample mm -> projector px from {fit.n_points} points "
               f"({fit.n_inliers} inliers)")
    click.echo(f"reprojection error: RMS {fit.rms_px:.3f} px ({fit.rms_um:.2f} um), "
               f"max {fit.max_px:.3f} px ({fit.max_um:.2f} um)")
    click.echo(f"wrote {out} (projector geometry)")
