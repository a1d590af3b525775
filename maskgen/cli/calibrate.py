"""``maskgen calibrate material|projector``: fit lab data into a calibration JSON."""
from __future__ import annotations

from pathlib import Path

import click

from maskgen.errors import FileFormatError
from maskgen.fileio import atomic_write, plan_outputs, require_output_space


def _plot_path(plot: str | None, out: Path, suffix: str) -> Path | None:
    if plot is None:
        return None
    path = out.with_name(f"{out.stem}-{suffix}.png") if plot == "auto" else Path(plot)
    if path.suffix.lower() != ".png" or path.is_dir():
        raise click.UsageError(f"--plot {plot}: must name a .png file")
    return path


@click.group(help="""Fit calibration curves from lab data into one calibration JSON.

\b
Examples:
  maskgen calibrate material templates/data/demo_material.csv --out output/cal.json
  maskgen calibrate projector templates/data/demo_projector.csv --out output/cal.json""")
def calibrate():
    pass


_common = [
    click.option("--out", required=True, type=click.Path(dir_okay=False),
                 help="Calibration JSON; created, or the other part of an existing file is kept."),
    click.option("--plot", is_flag=False, flag_value="auto", default=None, metavar="[PATH]",
                 help="Also write a PNG of data, fits and residuals (bare: beside --out)."),
    click.option("--wavelength", "wavelength_nm", type=float, default=None, help="Wavelength, nm."),
    click.option("--date", type=str, default=None, help="Measurement date (ISO, e.g. 2026-12-13)."),
    click.option("--force", is_flag=True, help="Replace an existing part or plot."),
    click.option("--allow-non-monotone", is_flag=True,
                 help="Accept data that are not monotone within their noise: the curve is made "
                      "monotone, and the warning is stored in the file and repeated by every "
                      "design that uses it."),
]


def _apply(options):
    def deco(f):
        for o in reversed(options):
            f = o(f)
        return f
    return deco


def _fit_and_write(part: str, csv: str, out: str, plot: str | None, force: bool, fit, plot_fn) -> None:
    """Check the files, fit (``fit()``), store the ``part`` in ``out``, write the plot.

    Both files are planned together before the first is written: paths (no two the same
    file, none the input), what may be replaced, then -- once their bytes are known --
    their sizes against the free space."""
    from maskgen.calibration.store import dumps, merged_calibration

    if not Path(csv).exists():
        raise FileFormatError(f"{csv}: no such file")
    out = Path(out)
    plot_path = _plot_path(plot, out, part)
    # --out may exist without --force (the other part is kept): only the plot must be free
    plan_outputs([("--out", out), ("--plot", plot_path)], force=True, inputs=[csv])
    plan_outputs([("--plot", plot_path)], force=force)
    result = fit()
    files = [(out, dumps(merged_calibration(out, force=force, **{part: result})),
              f"{part} calibration")]
    if plot_path:
        files.append((plot_path, plot_fn(result), "plot"))
    require_output_space([(path, len(blob)) for path, blob, _ in files])
    click.echo(result.summary())
    for path, blob, what in files:
        atomic_write(path, blob, force=True if path == out else force)
        click.echo(f"wrote {path} ({what})")


@calibrate.command(help="""Material curve intensity -> lambda_par from a lab CSV.

Columns: intensity_mw_cm2 and lambda_par (or strain = 1 - lambda_par); optional
exposure_s, sample. ';' separators and decimal commas are accepted; replicates are
averaged; a monotone PCHIP and a Hill fit (with parameter uncertainties) are reported.

\b
Example:
  maskgen calibrate material data.csv --out cal.json --plot --wavelength 365""")
@click.argument("csv", type=click.Path(dir_okay=False))
@_apply(_common)
@click.option("--model", type=click.Choice(["pchip", "hill"]), default="pchip", show_default=True,
              help="Curve used to invert lambda_par -> intensity.")
@click.option("--temperature", "temperature_c", type=float, default=None, help="Temperature, deg C.")
@click.option("--exposure", "exposure_s", type=float, default=None, help="Exposure time, s.")
@click.option("--sample", type=str, default=None, help="Sample name.")
def material(csv, out, plot, wavelength_nm, date, force, allow_non_monotone, model, temperature_c,
             exposure_s, sample):
    from maskgen.calibration import fit_material, plot_material, read_material_csv

    _fit_and_write("material", csv, out, plot, force, lambda: fit_material(
        read_material_csv(csv), model=model, wavelength_nm=wavelength_nm,
        temperature_c=temperature_c, exposure_s=exposure_s, date=date, sample=sample,
        allow_non_monotone=allow_non_monotone), plot_material)


@calibrate.command(help="""Projector response grey -> intensity from a power-meter CSV.

Columns: grey, intensity_mw_cm2. A monotone table (default) or a gamma fit.
--measured-in says how the levels were shown while the meter read them: 'video'
(grey frames through HDMI/DisplayPort, where the projector applies its gamma) or
'patterns' (a DMD pattern mode: bit-planes or 8-bit patterns, dose linear in mirror
on-time). 'maskgen frames' uses a video table for video frames only; for pattern modes
it takes just the full-on intensity and the black level from it, and levels are
linear in on-time. A 'patterns' table is used as measured in pattern modes and
refused for video frames.

\b
Example:
  maskgen calibrate projector power.csv --out cal.json --plot
  maskgen calibrate projector dmd-power.csv --measured-in patterns --out cal.json""")
@click.argument("csv", type=click.Path(dir_okay=False))
@_apply(_common)
@click.option("--model", type=click.Choice(["table", "gamma"]), default="table", show_default=True,
              help="Curve used to invert intensity -> grey.")
@click.option("--bits", type=click.Choice(["8", "16"]), default=None,
              help="Grey depth of the data. [default: from the largest grey level]")
@click.option("--measured-in", "measured_in", type=click.Choice(["video", "patterns"]), default="video",
              show_default=True, help="How the levels were shown while measuring: video input "
              "(gamma applied) or a DMD pattern mode (linear in on-time).")
def projector(csv, out, plot, wavelength_nm, date, force, allow_non_monotone, model, bits,
              measured_in):
    from maskgen.calibration import fit_projector, plot_projector, read_projector_csv

    _fit_and_write("projector", csv, out, plot, force, lambda: fit_projector(
        read_projector_csv(csv), model=model, bits=None if bits is None else int(bits),
        wavelength_nm=wavelength_nm, date=date, measured_in=measured_in,
        allow_non_monotone=allow_non_monotone), plot_projector)
