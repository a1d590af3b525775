"""Write a design's outputs: plan every destination first, render, write atomically,
say what was written.  Shared by the pattern commands, ``disk`` and ``build``; the
rendering itself is the library's (:func:`maskgen.render.render_outputs`,
:class:`maskgen.disk.calibrated.DiskDesign`)."""
from __future__ import annotations

import math
from pathlib import Path

import click

from maskgen.fileio import atomic_write, plan_outputs, require_output_space
from maskgen.layout import Layout
from maskgen.render import render_outputs
from maskgen.render.options import render_options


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


def report_path(report: str | None, outs: list[Path]) -> Path | None:
    if report is None:
        return None
    if report == "auto":
        return outs[0].with_suffix(".json")
    return Path(report)


def write_pattern(pattern: str, values: dict, outs: list[Path], output_values: dict, *,
                  report: str | None, force: bool, command: str) -> list[Path]:
    """Build a registered pattern from plain values, say what it is, write its outputs."""
    import threading

    from maskgen.cli import progress
    from maskgen.patterns.registry import build_layout

    # a build is one library call: say once on stderr when it passes 2 s (a 200 x 200
    # array takes ~5 s), rather than nothing until the rendering's progress starts
    slow = threading.Timer(progress.MIN_S, lambda: click.echo(
        f"  building the {pattern} layout (over {progress.MIN_S:g} s) ...", err=True))
    slow.daemon = True
    slow.start()
    try:
        layout = build_layout(pattern, values)
    finally:
        slow.cancel()
    summarise(layout)
    return write_outputs(layout, outs, output_values, report=report, force=force, command=command)


def write_outputs(layout: Layout, outs: list[Path], output_values: dict, *,
                  report: str | None, force: bool, command: str) -> list[Path]:
    """Render ``layout`` to every path in ``outs`` (and the report); nothing is written
    unless every destination is free (or ``force``) and every rendering succeeded."""
    options = render_options(output_values)
    rep = report_path(report, outs)
    plan_outputs([*(("--out", p) for p in outs), ("--report", rep)], force=force)
    from maskgen.cli.progress import FrameProgress

    shown = FrameProgress()  # stderr, once rendering has run (or will run) over 2 s
    try:
        rendered = render_outputs(layout, outs, options, report=rep, command=command,
                                  progress=shown.step(1, 1, "rendering"))
    finally:
        shown.done()
    if options.min_feature_um is not None:  # what the relief did (drawn from it just now)
        from maskgen.render._mask import mask_layout

        click.echo(f"  {mask_layout(layout, options)[1].summary()}")
    require_output_space([(path, len(blob)) for path, _, blob in rendered])
    written = []
    for path, fmt, blob in rendered:
        atomic_write(path, blob, force=force)
        written.append(path)
        click.echo(f"wrote {path} ({fmt.name if fmt is not None else 'report'})")
    return written


#: What ``maskgen disk`` writes as ``--out``, by extension.
DISK_OUTPUTS = (".png", ".html")


def write_disk(values: dict, outs: list[Path], output_values: dict, *, report: str | None,
               plot: str | None, force: bool, command: str) -> list[Path]:
    """Design a disk through its calibration (:func:`maskgen.disk.calibrated.design_disk`),
    say what it needs and delivers, and write the map, report, plot or HTML page."""
    from maskgen.disk.calibrated import design_disk
    from maskgen.render.grey import Dither

    for p in outs:
        if p.suffix.lower() not in DISK_OUTPUTS:
            raise click.UsageError(f"--out {p}: grey-scale maps are written as .png (or .html, "
                                   "the design report)")
    rep = None if report is None else (outs[0].with_suffix(".json") if report == "auto" else Path(report))
    plot_path = None if plot is None else (outs[0].with_name(outs[0].stem + "-plot.png")
                                           if plot == "auto" else Path(plot))
    plan_outputs([*(("--out", p) for p in outs), ("--report", rep), ("--plot", plot_path)],
                 force=force, inputs=[values.get("calibration"), values.get("profile")])
    dd = design_disk({**values, **output_values})
    d, grey_map, options, (lam_lo, lam_hi) = dd.design, dd.grey_map, dd.options, dd.lambda_range
    blob = dd.png_bytes(command)
    page = dd.html_bytes(command) if any(p.suffix.lower() == ".html" for p in outs) else None
    click.echo(f"disk {dd.target}: R_sheet={d.radius:g} mm hole={d.hole:g} mm nu={d.nu:g}  "
               f"lambda_par in [{d.lambda_required_min:.5f}, {d.lambda_required_max:.5f}] "
               f"(calibration delivers [{lam_lo:.5f}, {lam_hi:.5f}])")
    click.echo(f"  rim radius {d.rim_radius:.4f} mm, height {d.height:.4f} mm"
               + (f", polar angle {math.degrees(d.polar_angle_rad):.3f} deg" if d.polar_angle_rad else ""))
    if options.dither is Dither.NONE:
        click.echo(f"  {options.bits}-bit: quantisation error in lambda_par <= "
                   f"{grey_map.quantisation_error:.3g}, interpolation error {grey_map.interpolation_error:.2g}")
    else:
        click.echo(f"  dithered ({options.dither.value}): mean lit-fraction error {grey_map.lit_fraction_error:+.2e}")
    for w in dd.warnings:
        click.echo(f"  warning: {w}")
    report_blob = None if not rep else dd.report_bytes(command=command, outputs=[str(p) for p in outs])
    plot_blob = None if not plot_path else dd.plot_png()
    require_output_space([(p, len(page if p.suffix.lower() == ".html" else blob)) for p in outs]
                         + [(q, len(b)) for q, b in ((rep, report_blob), (plot_path, plot_blob)) if q])
    written = []
    for p in outs:
        if p.suffix.lower() == ".html":
            atomic_write(p, page, force=force)
            click.echo(f"wrote {p} (design report)")
        else:
            atomic_write(p, blob, force=force)
            click.echo(f"wrote {p} ({grey_map.pixels.shape[1]} x {grey_map.pixels.shape[0]} px, "
                       f"{options.dpi:g} dpi)")
        written.append(p)
    if rep:
        atomic_write(rep, report_blob, force=force)
        click.echo(f"wrote {rep} (report)")
        written.append(rep)
    if plot_path:
        atomic_write(plot_path, plot_blob, force=force)
        click.echo(f"wrote {plot_path} (plot)")
        written.append(plot_path)
    return written
