"""Write a layout's outputs: check every destination first, render, write atomically."""
from __future__ import annotations

import json
from pathlib import Path

import click

from maskgen.fileio import atomic_write, plan_outputs
from maskgen.layout import Layout
from maskgen.render import provenance, render_bytes
from maskgen.render.options import OutputFormat, PngMode, RenderOptions, Tone
from maskgen.render.report import report_bytes
from maskgen.cli.options import OUTPUT_DEFAULTS


def render_options(values: dict) -> RenderOptions:
    v = {**OUTPUT_DEFAULTS, **{k: x for k, x in values.items() if x is not None}}
    return RenderOptions(tone=Tone(v["tone"]), mirror=bool(v["mirror"]), dpi=float(v["dpi"]),
                         png_mode=PngMode(v["png_mode"]), margin_mm=float(v["margin"]),
                         scale_bar=bool(v["scale_bar"]), label=bool(v["label"]),
                         marks=bool(v["marks"]))


def report_path(report: str | None, outs: list[Path]) -> Path | None:
    if report is None:
        return None
    if report == "auto":
        return outs[0].with_suffix(".json")
    return Path(report)


def write_outputs(layout: Layout, outs: list[Path], output_values: dict, *,
                  report: str | None, force: bool, command: str) -> list[Path]:
    """Render ``layout`` to every path in ``outs`` (and the report); nothing is written
    unless every destination is free (or ``force``) and every rendering succeeded."""
    options = render_options(output_values)
    formats = [OutputFormat.from_path(p) for p in outs]
    rep = report_path(report, outs)
    plan_outputs([*(("--out", p) for p in outs), ("--report", rep)], force=force)
    prov = provenance(layout, command=command, render_options=options_dict(options))
    blobs = [render_bytes(layout, fmt, options, prov) for fmt in formats]
    written = []
    for path, fmt, blob in zip(outs, formats, blobs):
        atomic_write(path, blob, force=force)
        written.append(path)
        click.echo(f"wrote {path} ({fmt.value})")
    if rep:
        blob = report_bytes(layout, outputs=[str(p) for p in outs], options=options, provenance=prov)
        atomic_write(rep, blob, force=force)
        written.append(rep)
        click.echo(f"wrote {rep} (report)")
    return written


def options_dict(options: RenderOptions) -> dict:
    out = {}
    for k, v in options.__dict__.items():
        out[k] = v.value if hasattr(v, "value") else v
    return json.loads(json.dumps(out))
