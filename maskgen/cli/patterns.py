"""The pattern commands: cone, anticone, array, bistrip, snap."""
from __future__ import annotations

import math
from pathlib import Path

import click

from maskgen.cli.layouts import PATTERNS, build_layout
from maskgen.cli.options import material_options, output_options, sheet_options
from maskgen.cli.outputs import write_outputs
from maskgen.layout import Layout

OUTPUT_KEYS = ("tone", "mirror", "dpi", "png_mode", "margin", "marks", "label", "scale_bar")


def summarise(layout: Layout) -> None:
    m = layout.material
    click.echo(f"{layout.name}: lambda_par={m.lam_par:g} nu={m.nu:g} lambda_perp={m.lam_perp:.6g} "
               f"theta={m.theta_deg:.4f} deg Omega={math.degrees(m.cone_deficit_rad):.4f} deg")
    if layout.tips:
        n_pos = sum(t.sign > 0 for t in layout.tips)
        click.echo(f"  tips: {n_pos} deficit (cone), {len(layout.tips) - n_pos} surplus (anti-cone)")
    for key in ("pyramid_height_mm", "saddle_half_height_mm", "max_deviation_mm"):
        if key in layout.predictions:
            click.echo(f"  {key} = {layout.predictions[key]:.6g}")
    for note in layout.notes:
        click.echo(f"  {note}")


def run(pattern: str, kwargs: dict) -> None:
    """Shared body of every pattern command (and of ``build``)."""
    outs = [Path(p) for p in kwargs.pop("outs", ())] or [Path("output") / f"{pattern}.svg"]
    report = kwargs.pop("report", None)
    force = kwargs.pop("force", False)
    output_values = {k: kwargs.pop(k, None) for k in OUTPUT_KEYS}
    if "lam_par" in kwargs:
        kwargs["lambda"] = kwargs.pop("lam_par")
    layout = build_layout(pattern, {k: v for k, v in kwargs.items() if k in PATTERNS[pattern]})
    summarise(layout)
    write_outputs(layout, outs, output_values, report=report, force=force,
                  command=f"maskgen {pattern}")


def _help(text: str, example: str) -> str:
    return f"{text}\n\n\b\nExample:\n  {example}"


@click.command(help=_help(
    "Cone: four rays at +-theta from the centre; the wedges containing the y axis are lit "
    "and close up into a cone tip (angular deficit Omega).",
    "maskgen cone --lambda 0.9 --size 20 --out output/cone.svg --out output/cone.png"))
@material_options
@sheet_options
@output_options
def cone(**kwargs):
    run("cone", kwargs)


@click.command(help=_help(
    "Anti-cone: the dual of the cone; the wedges containing the x axis are lit and open up "
    "into a saddle-like tip (angular surplus Omega).",
    "maskgen anticone --lambda 0.8 --size 20 --out output/anticone.dxf"))
@material_options
@sheet_options
@output_options
def anticone(**kwargs):
    run("anticone", kwargs)


@click.command(help=_help(
    "Array: nx x ny cone cells tiling the sheet; the +-theta lines run on across cells, "
    "giving cone tips at cell centres and anti-cone tips where the lines kink.",
    "maskgen array --lambda 0.8 --size 40 --nx 3 --ny 2 --out output/array.svg"))
@material_options
@sheet_options
@click.option("--nx", type=int, default=None, help="Cells along x (1-200). [default: 2]")
@click.option("--ny", type=int, default=None, help="Cells along y (1-200). [default: 2]")
@output_options
def array(**kwargs):
    run("array", kwargs)


@click.command(help=_help(
    "Bi-strip: a strip (width along the director, height across) lit on one side of a "
    "join. The zig-zag join at +-theta is compatible; the straight join is not (built "
    "for comparison and labelled INCOMPATIBLE).",
    "maskgen bistrip --lambda 0.8 --width 40 --height 10 --teeth 4 --out output/bistrip.svg"))
@material_options
@sheet_options
@click.option("--join", type=click.Choice(["zigzag", "straight"]), default=None,
              help="Join shape. [default: zigzag]")
@click.option("--teeth", type=int, default=None, help="Whole zig-zag teeth across the strip. [default: 4]")
@click.option("--pitch", type=float, default=None, help="Tooth pitch along y, mm (overrides --teeth).")
@click.option("--lit-side", type=click.Choice(["right", "left"]), default=None,
              help="Which half is lit (x > 0 or x < 0). [default: right]")
@output_options
def bistrip(**kwargs):
    run("bistrip", kwargs)


@click.command(help=_help(
    "Snap a user interface curve to the nearest compatible zig-zag. A closed curve lights "
    "its inside; an open one must cross the sheet and lights its left side. The maximum "
    "deviation from the curve (mm) is reported.",
    "maskgen snap --lambda 0.8 --input curve.svg --tooth 0.5 --out output/snap.svg"))
@material_options
@click.option("--points", type=str, default=None, help="The curve as 'x,y x,y ...' in mm.")
@click.option("--input", "input", type=click.Path(dir_okay=False), default=None,
              help="Curve file: .svg (path/polyline/line), .dxf (polylines, lines), .csv (x,y mm).")
@click.option("--path-index", type=int, default=None, help="Which path of --input to use. [default: 0]")
@click.option("--tooth", type=float, default=None,
              help="Longest zig-zag tooth along the curve, mm: smaller strays less. [default: 1]")
@click.option("--closed/--open", default=None, help="Treat the curve as a ring. [default: auto]")
@click.option("--lit-side", type=click.Choice(["inside", "outside", "left", "right"]), default=None,
              help="Lit side: inside/outside a closed curve, left/right of an open one.")
@click.option("--sheet", type=str, default=None, help="Sheet rectangle 'x0,y0,x1,y1', mm.")
@sheet_options
@click.option("--corner-deg", type=float, default=None,
              help="Curve vertices turning more than this (deg) are kept as zig-zag stations. [default: 30]")
@output_options
def snap(**kwargs):
    run("snap", kwargs)


COMMANDS = [cone, anticone, array, bistrip, snap]
