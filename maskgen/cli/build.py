"""``maskgen build TEMPLATE``: render a template, command-line options overriding it."""
from __future__ import annotations

import sys
from pathlib import Path

import click

from maskgen.cli.disk import DISK_KEYS, DISK_OUTPUT_KEYS, run_disk
from maskgen.cli.layouts import PATTERNS
from maskgen.cli.options import material_options, output_options, sheet_options
from maskgen.cli.patterns import OUTPUT_KEYS, run
from maskgen.errors import TemplateError
from maskgen.templates import resolve_template

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

OUTPUT_TABLE_KEYS = set(OUTPUT_KEYS) | {"formats", "name", "report"}
DISK_OUTPUT_TABLE_KEYS = set(DISK_OUTPUT_KEYS) | {"name", "report", "plot"}
FORMATS = ("svg", "png", "dxf", "gds", "html")


def parse_set(items: tuple[str, ...]) -> dict:
    """``KEY=VALUE`` overrides, VALUE read as a TOML value (a bare word as a string)."""
    out = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key:
            raise TemplateError(f"--set {item!r} must be KEY=VALUE")
        try:
            out[key] = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = raw.strip()
    return out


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
    if pattern not in (*PATTERNS, "disk"):
        raise TemplateError(f"{path}: pattern={pattern!r} must be one of {', '.join(PATTERNS)}, disk")
    output = data.pop("output", {})
    if not isinstance(output, dict):
        raise TemplateError(f"{path}: [output] must be a table")
    allowed_out = DISK_OUTPUT_TABLE_KEYS if pattern == "disk" else OUTPUT_TABLE_KEYS
    unknown = sorted(set(output) - allowed_out)
    if unknown:
        raise TemplateError(f"{path}: unknown key(s) in [output]: {', '.join(unknown)}; "
                            f"allowed: {', '.join(sorted(allowed_out))}")
    keys = DISK_KEYS if pattern == "disk" else PATTERNS[pattern]
    unknown = sorted(set(data) - set(keys))
    if unknown:
        raise TemplateError(f"{path}: unknown key(s) {', '.join(unknown)} for pattern {pattern!r}; "
                            f"allowed: {', '.join(keys)}")
    for key in ("input", "profile", "calibration"):  # files named relative to the template
        value = data.get(key)
        if isinstance(value, str) and value != "demo" and not Path(value).is_absolute():
            data[key] = str(path.parent / value)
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


@click.command(help="""Render a template: a shipped one by name ('maskgen templates' lists them) or a
TOML file; command-line options override it.

--out is a folder (one file per format listed in the template's [output] formats,
named after the template) or a single file whose extension picks the format.

\b
Example:
  maskgen build cone --out output/ --lambda 0.8""")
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
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Override any template key (repeatable), e.g. --set curvature_radius=6.")
@output_options
def build(template, outs, overrides, **kwargs):
    template = resolve_template(template)
    pattern, values, output = load_template(template)
    sets = parse_set(overrides)
    if len(outs) > 1:
        raise click.UsageError("build takes one --out (a folder or a file)")
    if pattern == "disk":
        _build_disk(template, values, output, sets, outs, kwargs)
        return
    values.update({k: v for k, v in sets.items() if k in PATTERNS[pattern]})
    bad = sorted(k for k in sets if k not in PATTERNS[pattern])
    if bad:
        raise TemplateError(f"--set {', '.join(bad)}: not a key of pattern {pattern!r}")
    given = {("lambda" if k == "lam_par" else k): v for k, v in kwargs.items()
             if v is not None and k not in OUTPUT_KEYS and k not in ("report", "force")}
    wrong = sorted(k for k in given if k not in PATTERNS[pattern])
    if wrong:
        names = ", ".join("--" + k.replace("_", "-") for k in wrong)
        raise click.UsageError(f"{names} do(es) not apply to pattern {pattern!r}")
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


def _build_disk(template: Path, values: dict, output: dict, sets: dict, outs, kwargs) -> None:
    bad = sorted(k for k in sets if k not in DISK_KEYS and k not in DISK_OUTPUT_KEYS)
    if bad:
        raise TemplateError(f"--set {', '.join(bad)}: not a key of a disk template")
    cli = {"lambda": kwargs.get("lam_par"), "nu": kwargs.get("nu")}
    for k in ("size", "width", "height", "nx", "ny", "join", "teeth", "pitch", "lit_side", "tooth",
              "points", "input", "path_index", "sheet", "corner_deg", "tone", "png_mode",
              "marks", "label", "scale_bar"):
        if kwargs.get(k) is not None:
            raise click.UsageError(f"--{k.replace('_', '-')} does not apply to a disk template; "
                                   "use --set KEY=VALUE")
    merged = {**values, **{k: v for k, v in sets.items() if k in DISK_KEYS},
              **{k: v for k, v in cli.items() if v is not None}}
    out_values = {k: output.get(k) for k in DISK_OUTPUT_KEYS}
    out_values.update({k: v for k, v in sets.items() if k in DISK_OUTPUT_KEYS})
    for k in ("dpi", "mirror", "margin"):
        if kwargs.get(k) is not None:
            out_values[k] = kwargs[k]
    name = output.get("name", template.stem)
    dest = Path(outs[0]) if outs else Path("output/")
    if str(dest).endswith(("/", "\\")) or dest.is_dir() or not dest.suffix:
        dest = dest / f"{name}.png"
    report = kwargs.get("report") or ("auto" if output.get("report") else None)
    plot = "auto" if output.get("plot") else None
    run_disk(merged, [dest], out_values, report=report, plot=plot,
             force=kwargs.get("force", False), command=f"maskgen build {template}")
