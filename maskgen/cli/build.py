"""``maskgen build TEMPLATE``: render a template, command-line options overriding it."""
from __future__ import annotations

import sys
from pathlib import Path

import click

from maskgen.cli.layouts import PATTERNS
from maskgen.cli.options import OUTPUT_DEFAULTS, material_options, output_options, sheet_options
from maskgen.cli.patterns import OUTPUT_KEYS, run
from maskgen.errors import TemplateError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

OUTPUT_TABLE_KEYS = set(OUTPUT_KEYS) | {"formats", "name", "report"}
FORMATS = ("svg", "png", "dxf", "gds")


def load_template(path: Path) -> tuple[str, dict, dict]:
    """(pattern, pattern values, output values) from a template TOML; unknown keys refused."""
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise TemplateError(f"{path}: no such template") from None
    except tomllib.TOMLDecodeError as exc:
        raise TemplateError(f"{path}: not valid TOML ({exc})") from None
    pattern = data.pop("pattern", None)
    if pattern not in PATTERNS:
        raise TemplateError(f"{path}: pattern={pattern!r} must be one of {', '.join(PATTERNS)}")
    output = data.pop("output", {})
    if not isinstance(output, dict):
        raise TemplateError(f"{path}: [output] must be a table")
    unknown = sorted(set(output) - OUTPUT_TABLE_KEYS)
    if unknown:
        raise TemplateError(f"{path}: unknown key(s) in [output]: {', '.join(unknown)}; "
                            f"allowed: {', '.join(sorted(OUTPUT_TABLE_KEYS))}")
    unknown = sorted(set(data) - set(PATTERNS[pattern]))
    if unknown:
        raise TemplateError(f"{path}: unknown key(s) {', '.join(unknown)} for pattern {pattern!r}; "
                            f"allowed: {', '.join(PATTERNS[pattern])}")
    return pattern, data, output


def _outs(out: str | None, pattern: str, output: dict, template: Path) -> list[Path]:
    name = output.get("name", template.stem)
    formats = output.get("formats", ["svg"])
    if isinstance(formats, str):
        formats = [formats]
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise TemplateError(f"{template}: formats {bad} not in {', '.join(FORMATS)}")
    if out is None:
        out = "output/"
    dest = Path(out)
    if out.endswith(("/", "\\")) or dest.is_dir() or not dest.suffix:
        return [dest / f"{name}.{fmt}" for fmt in formats]
    return [dest]


@click.command(help="""Render a template (templates/*.toml); command-line options override it.

--out is a folder (one file per format listed in the template's [output] formats,
named after the template) or a single file whose extension picks the format.

\b
Example:
  maskgen build templates/cone.toml --out output/ --lambda 0.8""")
@click.argument("template", type=click.Path(dir_okay=False))
@material_options
@sheet_options
@click.option("--nx", type=int, default=None, help="Cells along x (array).")
@click.option("--ny", type=int, default=None, help="Cells along y (array).")
@click.option("--join", type=click.Choice(["zigzag", "straight"]), default=None, help="Join (bistrip).")
@click.option("--teeth", type=int, default=None, help="Teeth across the strip (bistrip).")
@click.option("--pitch", type=float, default=None, help="Tooth pitch, mm (bistrip).")
@click.option("--lit-side", type=str, default=None, help="Lit side (bistrip, snap).")
@click.option("--tooth", type=float, default=None, help="Tooth size, mm (snap).")
@click.option("--points", type=str, default=None, help="Curve 'x,y x,y ...', mm (snap).")
@click.option("--input", "input", type=str, default=None, help="Curve file (snap).")
@click.option("--path-index", type=int, default=None, help="Path of --input (snap).")
@click.option("--sheet", type=str, default=None, help="Sheet 'x0,y0,x1,y1', mm (snap).")
@click.option("--corner-deg", type=float, default=None, help="Corner angle, deg (snap).")
@output_options
def build(template, outs, **kwargs):
    template = Path(template)
    pattern, values, output = load_template(template)
    if len(outs) > 1:
        raise click.UsageError("build takes one --out (a folder or a file)")
    given = {("lambda" if k == "lam_par" else k): v for k, v in kwargs.items()
             if v is not None and k not in OUTPUT_KEYS and k not in ("report", "force")}
    wrong = sorted(k for k in given if k not in PATTERNS[pattern])
    if wrong:
        names = ", ".join("--" + k.replace("_", "-") for k in wrong)
        raise click.UsageError(f"{names} do(es) not apply to pattern {pattern!r}")
    if "input" in values and not Path(values["input"]).is_absolute():
        values["input"] = str(template.parent / values["input"])
    merged = {**values, **given}
    if pattern == "snap" and "points" in given:
        merged.pop("input", None)
    if pattern == "snap" and "input" in given:
        merged.pop("points", None)
    for k in OUTPUT_KEYS:
        if kwargs.get(k) is None and k in output:
            kwargs[k] = output[k]
    report = kwargs.get("report")
    if report is None and output.get("report"):
        report = "auto"
    if "lambda" in merged:
        merged["lam_par"] = merged.pop("lambda")
    run(pattern, {**merged, **{k: kwargs.get(k) for k in OUTPUT_KEYS},
                  "outs": [str(p) for p in _outs(outs[0] if outs else None, pattern, output, template)],
                  "report": report, "force": kwargs.get("force", False)})
