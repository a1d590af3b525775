"""Options shared by several commands, as reusable decorators (rasterio-style)."""
from __future__ import annotations

import math

import click

from maskgen.render.options import PngMode, Tone


class FiniteRange(click.FloatRange):
    """A float in a range that is also finite: click's FloatRange lets ``nan`` through."""

    name = "float"

    def convert(self, value, param, ctx):
        rv = super().convert(value, param, ctx)
        if not math.isfinite(rv):
            self.fail(f"{rv!r} is not a finite number in the range {self._describe_range()}", param, ctx)
        return rv


def _stack(*decorators):
    def apply(f):
        for d in reversed(decorators):
            f = d(f)
        return f
    return apply


material_options = _stack(
    click.option("--lambda", "lam_par", type=float, default=None,
                 help="Stretch along the director when lit, lambda_par (dimensionless, > 0; "
                      "< 1 contracts). [default: 0.9]"),
    click.option("--nu", type=float, default=None,
                 help="Perpendicular stretch exponent: lambda_perp = lambda_par^-nu "
                      "(0.5 LCE, ~2 photo-glass, 0 barromorph). [default: 0.5]"),
)

sheet_options = _stack(
    click.option("--size", type=float, default=None, help="Side of a square sheet, mm."),
    click.option("--width", type=float, default=None, help="Sheet extent along x (the director), mm."),
    click.option("--height", type=float, default=None, help="Sheet extent along y, mm."),
)

output_options = _stack(
    click.option("--out", "outs", multiple=True, type=click.Path(dir_okay=True),
                 help="Output file (repeatable); the format comes from the extension: "
                      ".svg .png .dxf .gds, or .html for the design report. [default: output/<pattern>.svg]"),
    click.option("--tone", type=click.Choice([t.value for t in Tone]), default=None,
                 help="lit-clear: lit regions transmit, the rest of the sheet is opaque; "
                      "lit-opaque: lit regions drawn opaque (for a negative process). "
                      "[default: lit-clear]"),
    click.option("--mirror/--no-mirror", default=None,
                 help="Mirror left-right for right-reading chrome/emulsion-down exposure. "
                      "[default: no-mirror]"),
    click.option("--dpi", type=float, default=None,
                 help="PNG resolution, dots per inch (25.4/dpi mm per pixel). [default: 2400]"),
    click.option("--png-mode", type=click.Choice([m.value for m in PngMode]), default=None,
                 help="grey: 8-bit, edges anti-aliased by area coverage; 1bit: exact "
                      "bilevel for film plotters. [default: grey]"),
    click.option("--margin", type=float, default=None,
                 help="Border around the sheet for marks and labels, mm. [default: 5]"),
    click.option("--marks/--no-marks", default=None,
                 help="Alignment crosses and corner squares outside the sheet."),
    click.option("--label/--no-label", default=None, help="Parameter label outside the sheet."),
    click.option("--scale-bar/--no-scale-bar", default=None, help="Scale bar outside the sheet."),
    click.option("--report", is_flag=False, flag_value="auto", default=None,
                 metavar="[PATH]",
                 help="Also write a JSON report (parameters, theta, Omega, tips, areas); "
                      "bare --report puts it beside the first output as <name>.json."),
    click.option("--force", is_flag=True, default=False, help="Overwrite existing files."),
)

#: Output option names and their defaults when neither the CLI nor a template sets them.
OUTPUT_DEFAULTS = {
    "tone": "lit-clear",
    "mirror": False,
    "dpi": 2400.0,
    "png_mode": "grey",
    "margin": 5.0,
    "marks": True,
    "label": True,
    "scale_bar": True,
}
