"""``maskgen disk TARGET``: grey-scale intensity map for a surface of revolution."""
from __future__ import annotations

import hashlib
import json
import math
from importlib import resources
from pathlib import Path

import click
import numpy as np

from maskgen.errors import DesignError, FileFormatError, TemplateError
from maskgen.fileio import atomic_write, plan_outputs

TARGETS = ("cone", "sphere", "cylinder", "truncated-cone", "negative-k", "profile")

from maskgen.render.grey import LAMBDA_SLACK  # noqa: E402  (shortfalls this small are clipped)

#: key -> default; the command and ``maskgen build`` (pattern = "disk") share them.
DISK_KEYS = {"target": None, "radius": 10.0, "hole": None, "nu": 0.5, "lambda": None,
             "sin_alpha": None, "curvature_radius": None, "profile": None, "columns": None,
             "inner_lambda": None, "calibration": None, "clip": False}
DISK_OUTPUT_KEYS = {"dpi": 1200.0, "bits": 8, "dither": "none", "margin": 1.0, "mirror": False,
                    "samples": 4097}


def load_calibration(source: str | None):
    """A calibration from a JSON path, or the shipped demo for ``"demo"``."""
    from maskgen.calibration import loads, read_calibration

    if source is None:
        raise DesignError("give --calibration cal.json (from 'maskgen calibrate'), or "
                          "--calibration demo for the shipped demonstration curves")
    if source == "demo":
        raw = resources.files("maskgen").joinpath("data/demo_calibration.json").read_bytes()
        return loads(raw, "demo"), "demo", hashlib.sha256(raw).hexdigest()
    path = Path(source)
    if not path.exists():
        raise FileFormatError(f"calibration={source!r}: no such file")
    raw = path.read_bytes()
    return read_calibration(path), str(path), hashlib.sha256(raw).hexdigest()


def build_target(v: dict):
    """The target surface from option values; the hole (reference) is the fixed inner rim."""
    from maskgen import disk

    t, hole = v["target"], v["hole"]
    annulus = t in ("cylinder", "truncated-cone", "negative-k")
    if annulus and not hole:
        raise DesignError(f"target {t!r} is an annulus: give --hole (inner radius, mm, > 0)")
    if t == "cone":
        if (v["lambda"] is None) == (v["sin_alpha"] is None):
            raise DesignError("disk cone needs exactly one of --lambda and --sin-alpha")
        return disk.UniformCone(lam_par=v["lambda"], sin_alpha=v["sin_alpha"], nu=v["nu"])
    if t == "sphere":
        if v["curvature_radius"] is None:
            raise DesignError("disk sphere needs --curvature-radius (mm, > 0)")
        return disk.SphereCap(curvature_radius=v["curvature_radius"])
    if t == "cylinder":
        return disk.Cylinder(inner_radius=hole)
    if t == "truncated-cone":
        if v["sin_alpha"] is None:
            raise DesignError("disk truncated-cone needs --sin-alpha (in (0, 1])")
        return disk.TruncatedCone(inner_radius=hole, sin_alpha=v["sin_alpha"])
    if t == "negative-k":
        if v["curvature_radius"] is None:
            raise DesignError("disk negative-k needs --curvature-radius (mm, > 0)")
        return disk.NegativeK(inner_radius=hole, curvature_radius=v["curvature_radius"])
    if t == "profile":
        if v["profile"] is None:
            raise DesignError("disk profile needs a CSV (rho,psi or r,z in mm)")
        if not Path(v["profile"]).exists():
            raise FileFormatError(f"profile={v['profile']!r}: no such file")
        return disk.Profile.from_csv(v["profile"], columns=v["columns"])
    raise TemplateError(f"target={t!r} must be one of {', '.join(TARGETS)}")


def make_design(v: dict, calibration):
    """Inverse design checked against what the calibration delivers."""
    from maskgen import disk

    lam_lo, lam_hi = calibration.lambda_range
    d = disk.design(build_target(v), v["radius"], nu=v["nu"], hole=v["hole"] or None,
                    inner_lambda=v["inner_lambda"], lam_min=lam_lo, clip=bool(v["clip"]))
    warnings = list(d.warnings)
    if lam_hi + 1e-12 < d.lambda_required_max <= lam_hi + LAMBDA_SLACK:
        warnings.append(f"lambda_par up to {d.lambda_required_max:.6g} is delivered as {lam_hi:.6g} "
                        f"(the light source's black level); difference below {LAMBDA_SLACK:g}")
    elif d.lambda_required_max > lam_hi + 1e-12:
        above = d.R_mm[d.lambda_par > lam_hi + 1e-12]
        msg = (f"the design needs lambda_par up to {d.lambda_required_max:.6g} at R in "
               f"[{above.min():.4g}, {above.max():.4g}] mm but the calibration delivers at most "
               f"{lam_hi:.6g}")
        if not v["clip"]:
            raise DesignError(msg + " (use --clip to clip)")
        warnings.append("clipped: " + msg)
    return d, warnings, (lam_lo, lam_hi)


def run_disk(values: dict, outs: list[Path], output_values: dict, *, report: str | None,
             plot: str | None, force: bool, command: str) -> None:
    from maskgen import __version__
    from maskgen.calibration import to_json_dict
    from maskgen.render.grey import Dither, GreyOptions, grey_png_bytes, render_disk

    v = {**DISK_KEYS, **{k: x for k, x in values.items() if x is not None}}
    o = {**DISK_OUTPUT_KEYS, **{k: x for k, x in output_values.items() if x is not None}}
    for p in outs:
        if p.suffix.lower() not in (".png", ".html"):
            raise click.UsageError(f"--out {p}: grey-scale maps are written as .png (or .html, "
                                   "the design report)")
    rep = None if report is None else (outs[0].with_suffix(".json") if report == "auto" else Path(report))
    plot_path = None if plot is None else (outs[0].with_name(outs[0].stem + "-plot.png")
                                           if plot == "auto" else Path(plot))
    plan_outputs([*(("--out", p) for p in outs), ("--report", rep), ("--plot", plot_path)],
                 force=force, inputs=[v.get("calibration"), v.get("profile")])
    options = GreyOptions(dpi=float(o["dpi"]), bits=int(o["bits"]), dither=Dither(o["dither"]),
                          margin_mm=float(o["margin"]), mirror=bool(o["mirror"]),
                          radial_samples=int(o["samples"]))
    calibration, cal_source, cal_sha = load_calibration(v["calibration"])
    try:
        d, warnings, (lam_lo, lam_hi) = make_design(v, calibration)
    except DesignError as exc:  # the library names its keyword; the user typed an option
        raise DesignError(str(exc).replace("pass clip=True", "pass --clip")) from None

    def lam_at(R):
        return np.clip(d.lambda_at(R), lam_lo, lam_hi)

    grey_map = render_disk(lam_at, d.radius, d.hole, calibration, options)
    shape = d.predicted_shape()
    prov = {"maskgen_version": __version__, "command": command, "target": d.describe(),
            "calibration": {"source": cal_source, "sha256": cal_sha}, "warnings": warnings}
    blob = grey_png_bytes(grey_map, options, prov)
    if any(p.suffix.lower() == ".html" for p in outs):
        from maskgen.report.design import disk_html

        page = disk_html(d, grey_map, calibration, options, prov, warnings)
    describe = d.describe()
    click.echo(f"disk {v['target']}: R_sheet={d.radius:g} mm hole={d.hole:g} mm nu={d.nu:g}  "
               f"lambda_par in [{d.lambda_required_min:.5f}, {d.lambda_required_max:.5f}] "
               f"(calibration delivers [{lam_lo:.5f}, {lam_hi:.5f}])")
    click.echo(f"  rim radius {d.rim_radius:.4f} mm, height {d.height:.4f} mm"
               + (f", polar angle {math.degrees(d.polar_angle_rad):.3f} deg" if d.polar_angle_rad else ""))
    if options.dither is Dither.NONE:
        click.echo(f"  {options.bits}-bit: quantisation error in lambda_par <= "
                   f"{grey_map.quantisation_error:.3g}, interpolation error {grey_map.interpolation_error:.2g}")
    else:
        click.echo(f"  dithered ({options.dither.value}): mean lit-fraction error {grey_map.lit_fraction_error:+.2e}")
    for w in warnings:
        click.echo(f"  warning: {w}")
    for p in outs:
        if p.suffix.lower() == ".html":
            atomic_write(p, page, force=force)
            click.echo(f"wrote {p} (design report)")
            continue
        atomic_write(p, blob, force=force)
        click.echo(f"wrote {p} ({grey_map.pixels.shape[1]} x {grey_map.pixels.shape[0]} px, "
                   f"{options.dpi:g} dpi)")
    if rep:
        R = np.linspace(d.hole, d.radius, 501)
        lam = lam_at(R)
        bits = options.bits
        levels = calibration.lambda_to_grey(lam, bits=bits)
        body = {
            **prov,
            "design": describe,
            "profile": {"R_mm": R.tolist(), "lambda_par": lam.tolist(),
                        "intensity_mw_cm2": np.asarray(calibration.lambda_to_intensity(lam)).tolist(),
                        "grey": np.asarray(levels.grey).tolist(),
                        "lambda_delivered": np.asarray(levels.lambda_delivered).tolist()},
            "grey_bits": bits,
            "quantisation_error_lambda": grey_map.quantisation_error,
            "interpolation_error_lambda": grey_map.interpolation_error,
            "dither": options.dither.value,
            "lit_fraction_error": grey_map.lit_fraction_error,
            "raster": {"dpi": options.dpi, "pixel_mm": options.pixel_mm, "mirror": options.mirror,
                       "width_px": int(grey_map.pixels.shape[1]), "height_px": int(grey_map.pixels.shape[0])},
            "predicted_shape": {**shape.describe(), "R_mm": shape.R_mm.tolist(),
                                "rho_mm": shape.rho_mm.tolist(), "psi_mm": shape.psi_mm.tolist(),
                                "z_mm": [None if not np.isfinite(z) else z for z in shape.z_mm.tolist()]},
            "target_profile": {"rho_mm": d.rho_mm.tolist(), "psi_mm": d.psi_mm.tolist(),
                               "z_mm": d.z_mm.tolist()},
            "calibration_used": {"source": cal_source, "sha256": cal_sha,
                                 "lambda_range": [lam_lo, lam_hi],
                                 "content": to_json_dict(calibration)},
            "outputs": [str(p) for p in outs],
        }
        atomic_write(rep, json.dumps(body, indent=1, default=_jsonable).encode(), force=force)
        click.echo(f"wrote {rep} (report)")
    if plot_path:
        from maskgen.render.disk_plot import disk_plot_png

        atomic_write(plot_path, disk_plot_png(d, shape, grey_map, calibration), force=force)
        click.echo(f"wrote {plot_path} (plot)")


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return str(value)


@click.command(help="""Grey-scale intensity map for a disk with concentric director.

TARGET is the surface of revolution to make: cone (--lambda or --sin-alpha), sphere
(--curvature-radius), cylinder and truncated-cone (annulus: --hole, --sin-alpha),
negative-k (annulus: --hole, --curvature-radius), or profile (a CSV, rho,psi or r,z in
mm). The inverse design (paper eq. 6-7) gives lambda_par(R); the calibration turns it
into intensity and grey levels. Lengths in mm.

\b
Example:
  maskgen disk sphere --radius 10 --curvature-radius 7 --calibration cal.json --out cap.png""")
@click.argument("target", type=click.Choice(TARGETS))
@click.argument("profile", required=False, type=click.Path(dir_okay=False))
@click.option("--radius", type=float, default=None, help="Sheet (outer) radius, mm. [default: 10]")
@click.option("--hole", type=float, default=None, help="Inner radius of an annulus, mm (the fixed inner rim).")
@click.option("--lambda", "lam_par", type=float, default=None, help="Uniform lambda_par (cone).")
@click.option("--sin-alpha", type=float, default=None, help="Sine of the cone semi-angle, (0, 1].")
@click.option("--curvature-radius", type=float, default=None, help="Sphere radius / negative-K length A, mm.")
@click.option("--columns", type=click.Choice(["rho,psi", "r,z"]), default=None,
              help="Meaning of a headerless profile CSV's two columns.")
@click.option("--inner-lambda", type=float, default=None,
              help="Annulus: lambda_par at the inner rim instead of a fixed rim (sets c of eq. 6).")
@click.option("--nu", type=float, default=None, help="lambda_perp = lambda_par^-nu. [default: 0.5]")
@click.option("--calibration", type=str, default=None,
              help="Calibration JSON from 'maskgen calibrate', or 'demo'.")
@click.option("--clip/--no-clip", default=None, help="Clip lambda_par to what can be delivered (warns).")
@click.option("--out", "outs", multiple=True, type=click.Path(dir_okay=False),
              help="Output PNG, or .html for the design report (repeatable). [default: output/disk-<target>.png]")
@click.option("--dpi", type=float, default=None, help="Resolution, dots per inch. [default: 1200]")
@click.option("--bits", type=click.Choice(["8", "16"]), default=None, help="Grey depth. [default: 8]")
@click.option("--dither", type=click.Choice(["none", "ordered", "diffusion"]), default=None,
              help="Binary output dithered instead of grey levels. [default: none]")
@click.option("--margin", type=float, default=None, help="Unlit border, mm. [default: 1]")
@click.option("--mirror/--no-mirror", default=None, help="Mirror left-right.")
@click.option("--samples", type=int, default=None,
              help="Radial grid points the chain is evaluated on (accuracy knob). [default: 4097]")
@click.option("--report", is_flag=False, flag_value="auto", default=None, metavar="[PATH]",
              help="Sidecar JSON: lambda_par(R), intensity(R), grey(R), calibration, predicted shape.")
@click.option("--plot", is_flag=False, flag_value="auto", default=None, metavar="[PATH]",
              help="PNG plot of lambda_par(R), the map and the predicted profile.")
@click.option("--force", is_flag=True, help="Overwrite existing files.")
def disk(target, profile, radius, hole, lam_par, sin_alpha, curvature_radius, columns, inner_lambda,
         nu, calibration, clip, outs, dpi, bits, dither, margin, mirror, samples, report, plot, force):
    values = {"target": target, "radius": radius, "hole": hole, "lambda": lam_par,
              "sin_alpha": sin_alpha, "curvature_radius": curvature_radius, "profile": profile,
              "columns": columns, "inner_lambda": inner_lambda, "nu": nu,
              "calibration": calibration, "clip": clip}
    output_values = {"dpi": dpi, "bits": None if bits is None else int(bits), "dither": dither,
                     "margin": margin, "mirror": mirror, "samples": samples}
    outs = [Path(p) for p in outs] or [Path("output") / f"disk-{target}.png"]
    run_disk(values, outs, output_values, report=report, plot=plot, force=force,
             command=f"maskgen disk {target}")
