"""``maskgen build TEMPLATE``: render a template, command-line options overriding it."""
from __future__ import annotations

from pathlib import Path

import click

from maskgen.cli.options import (disk_params, display_flag, merged_pattern_params, output_options,
                                 params_options, speak_flags)
from maskgen.cli.outputs import write_disk, write_pattern
from maskgen.errors import TemplateError
from maskgen.render.options import RENDER_PARAMS
from maskgen.template_values import load_template, parse_set, split_overrides
from maskgen.templates import resolve_template

#: Output options a disk template takes from the command line (the rest via --set).
DISK_CLI_OUTPUTS = ("dpi", "mirror", "margin")


def _outs(out: str | None, output: dict, template: Path) -> list[Path]:
    from maskgen.render.formats import format_names, get_format

    name = output.get("name", template.stem)
    formats = output.get("formats", ["svg"])
    if isinstance(formats, str):
        formats = [formats]
    bad = [f for f in formats if f not in format_names()]
    if bad:
        raise TemplateError(f"{template}: formats {bad} not in {', '.join(format_names())}")
    if out is None:
        out = "output/"
    dest = Path(out)
    if out.endswith(("/", "\\")) or dest.is_dir() or not dest.suffix:
        return [dest / f"{name}{get_format(fmt).extension}" for fmt in formats]
    return [dest]


@click.command(help="""Render a template: a shipped one by name ('maskgen templates' lists them) or a
TOML file; command-line options override it.

--out is a folder (one file per format listed in the template's [output] formats,
named after the template) or a single file whose extension picks the format.
A pattern's options apply to templates of that pattern; any template key can be set
with --set KEY=VALUE.

\b
Example:
  maskgen build cone --out output/ --lambda 0.8""")
@click.argument("template", type=click.Path(dir_okay=False))
@params_options(merged_pattern_params())
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE",
              help="Override any template key (repeatable), e.g. --set curvature_radius=6.")
@output_options
@click.pass_context
def build(ctx, template, outs, overrides, report, force, **kwargs):
    template = resolve_template(template)
    pattern, values, output = load_template(template)
    sets = parse_set(overrides)
    if len(outs) > 1:
        raise click.UsageError("build takes one --out (a folder or a file)")
    output_cli = {k: kwargs.pop(k) for k in RENDER_PARAMS}
    given = {k: v for k, v in kwargs.items() if v is not None}
    report = report or ("auto" if output.get("report") else None)
    command = f"maskgen build {template}"
    if pattern == "disk":
        _build_disk(ctx, template, values, output, sets, outs, given, output_cli, report, force, command)
        return
    set_values, set_outputs = split_overrides(pattern, sets)
    from maskgen.patterns.registry import get_pattern

    spec = get_pattern(pattern)
    wrong = sorted(k for k in given if k not in spec.keys)
    if wrong:
        flags = {p.name: display_flag(p) for p in merged_pattern_params()}
        names = ", ".join(flags[k] for k in wrong)
        raise click.UsageError(f"{names} do(es) not apply to pattern {pattern!r}")
    speak_flags(ctx, [spec.param(k) for k in given]
                + [p for k, p in RENDER_PARAMS.items() if output_cli[k] is not None])
    merged = {**values, **set_values, **given}
    if pattern == "snap" and "points" in given:  # a curve on the command line replaces the file
        merged.pop("input", None)
    if pattern == "snap" and "input" in given:
        merged.pop("points", None)
    output_values = {k: output.get(k) for k in RENDER_PARAMS}
    output_values.update({k: v for k, v in set_outputs.items()})
    output_values.update({k: v for k, v in output_cli.items() if v is not None})
    write_pattern(pattern, merged, _outs(outs[0] if outs else None, output, template), output_values,
                  report=report, force=force, command=f"maskgen {pattern}")


def _build_disk(ctx, template: Path, values: dict, output: dict, sets: dict, outs, given: dict,
                output_cli: dict, report, force: bool, command: str) -> None:
    from maskgen.disk.calibrated import DISK_OUTPUT_PARAMS

    set_values, set_outputs = split_overrides("disk", sets)
    disk_keys = {p.name for p in disk_params()}
    bad = [k for k in given if k not in disk_keys]
    bad += [k for k, v in output_cli.items() if v is not None and k not in DISK_CLI_OUTPUTS]
    if bad:
        flags = {p.name: display_flag(p) for p in merged_pattern_params()}
        flag = flags.get(bad[0], "--" + bad[0].replace("_", "-"))
        raise click.UsageError(f"{flag} does not apply to a disk template; use --set KEY=VALUE")
    speak_flags(ctx, [p for p in disk_params() if p.name in given]
                + [DISK_OUTPUT_PARAMS[k] for k in DISK_CLI_OUTPUTS if output_cli[k] is not None])
    merged = {**values, **set_values, **given}
    out_values = {k: output.get(k) for k in DISK_OUTPUT_PARAMS}
    out_values.update(set_outputs)
    out_values.update({k: output_cli[k] for k in DISK_CLI_OUTPUTS if output_cli[k] is not None})
    name = output.get("name", template.stem)
    dest = Path(outs[0]) if outs else Path("output/")
    if str(dest).endswith(("/", "\\")) or dest.is_dir() or not dest.suffix:
        dest = dest / f"{name}.png"
    plot = "auto" if output.get("plot") else None
    write_disk(merged, [dest], out_values, report=report, plot=plot, force=force, command=command)
