"""``maskgen check FILE``: judge every interface of a mask file."""
from __future__ import annotations

import json
from pathlib import Path

import click

from maskgen.check import ANGLE_TOL_DEG, MIN_LENGTH_MM, MISMATCH_TOL, check_geometry
from maskgen.cli.options import director_from_options, director_options, speak_flags
from maskgen.errors import FileFormatError
from maskgen.fileio import atomic_write, plan_outputs
from maskgen.mask_files import read_mask


@click.command(help="""Check that every lit/dark interface in a mask file is compatible.

Reads an SVG, DXF or GDS mask (maskgen's own, or one drawn by hand with a layer named
'lit'), measures each interface segment's angle to the director (x, or with --director
the local director at the segment's midpoint; default: the field the file records) and
its relative length mismatch |dl_A/dl - 1| for the given material, lists the
offenders, and exits 0 when all are within tolerance, 1 otherwise (2 for bad input).

\b
Example:
  maskgen check output/cone.svg --lambda 0.8
  maskgen check printed.svg --lambda 0.8 --director director.csv""")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--lambda", "lam_par", type=float, default=None,
              help="lambda_par to check against. [default: the one in the file's metadata]")
@click.option("--nu", type=float, default=None, help="nu to check against. [default: file's, else 0.5]")
@click.option("--angle-tol", type=float, default=ANGLE_TOL_DEG, show_default=True,
              help="Largest allowed angle error, deg.")
@click.option("--mismatch-tol", type=float, default=MISMATCH_TOL, show_default=True,
              help="Largest allowed relative length mismatch |dl_A/dl - 1|.")
@click.option("--min-length", type=float, default=MIN_LENGTH_MM, show_default=True,
              help="Ignore interface segments shorter than this, mm.")
@click.option("--json", "json_out", type=click.Path(dir_okay=False), default=None,
              help="Write the full result (every offender) as JSON.")
@click.option("--force", is_flag=True, help="Overwrite the --json file.")
@director_options
@click.pass_context
def check(ctx, file, lam_par, nu, angle_tol, mismatch_tol, min_length, json_out, force,
          director, center, director_dpi):
    speak_flags(ctx, (), {"lambda_par": "--lambda", "nu": "--nu"})
    path = Path(file)
    if not path.exists():
        raise FileFormatError(f"{path}: no such file")
    if json_out:
        plan_outputs([("--json", json_out)], force=force, inputs=[path])
    mask = read_mask(path, lambda_par=lam_par, nu=nu)
    lam_par, nu = mask.material.lam_par, mask.material.nu
    from maskgen.director.field import field_from_metadata

    field = director_from_options(director, center, director_dpi) or field_from_metadata(mask.metadata)
    if field is not None and not field.covers(mask.sheet.bounds):
        raise FileFormatError(f"--director={field.source}: the grid does not cover the sheet "
                              f"{tuple(round(b, 6) for b in mask.sheet.bounds)} mm")
    result = check_geometry(mask.lit, mask.sheet, mask.material, director_rad=mask.director_rad,
                            director=field,
                            angle_tol_deg=angle_tol, mismatch_tol=mismatch_tol,
                            min_length_mm=min_length, source=str(path))
    click.echo(f"{path}: lambda_par={lam_par:g} nu={nu:g} theta={result.theta_deg:.4f} deg")
    if field is not None:
        defects = ", ".join(f"({d.x_mm:g}, {d.y_mm:g}) mm charge {d.charge:+g}" for d in field.defects)
        click.echo(f"  director {field.spec()}: each segment against the local director at its "
                   f"midpoint; defects: {defects or 'none'}")
    click.echo(f"  {result.message}")
    if result.ignored_short:
        click.echo(f"  {result.ignored_short} segments shorter than {min_length:g} mm ignored")
    offenders = result.offenders()
    for o in offenders[:20]:
        (x0, y0), (x1, y1) = o["start_mm"], o["end_mm"]
        click.echo(f"  OFFENDER ({x0:.4f}, {y0:.4f}) -> ({x1:.4f}, {y1:.4f}) mm: angle "
                   f"{o['angle_deg']:.3f} deg ({o['angle_error_deg']:.3f} off), "
                   f"mismatch {o['mismatch']:.3e}")
    if len(offenders) > 20:
        click.echo(f"  ... and {len(offenders) - 20} more (see --json)")
    if json_out:
        extra = {"director": field.describe()} if field is not None else {}
        blob = json.dumps({**result.summary(), **extra, "file": str(path), "lambda_par": lam_par,
                           "nu": nu, "offender_list": offenders}, indent=2).encode()
        atomic_write(json_out, blob, force=force)
        click.echo(f"wrote {json_out} (json)")
    click.echo("PASS" if result.success else "FAIL")
    ctx.exit(0 if result.success else 1)
