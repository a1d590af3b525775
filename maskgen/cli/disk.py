"""``maskgen disk TARGET``: grey-scale intensity map for a surface of revolution.

Targets, their options and the help text come from the disk-target registry
(:mod:`maskgen.disk.registry`); the design is :func:`maskgen.disk.calibrated.design_disk`.
"""
from __future__ import annotations

from pathlib import Path

import click

from maskgen.cli.options import (disk_arguments, disk_options, disk_output_options, disk_params,
                                 speak_flags)
from maskgen.cli.outputs import write_disk
# other modules (cli/frames.py, bench/) import these names from here
from maskgen.calibration.sources import load_calibration  # noqa: F401
from maskgen.disk.calibrated import DISK_KEYS, DISK_OUTPUT_PARAMS, make_design  # noqa: F401
from maskgen.disk.registry import DISK_PARAMS, get_target, target_names


def _help() -> str:
    targets = ", ".join(get_target(name).summary for name in target_names())
    return f"""Grey-scale intensity map for a disk with concentric director.

TARGET is the surface of revolution to make: {targets}. The inverse design (paper
eq. 6-7) gives lambda_par(R); the calibration turns it into intensity and grey levels.
Lengths in mm.

\b
Example:
  maskgen disk sphere --radius 10 --curvature-radius 7 --calibration cal.json --out cap.png"""


@click.command(help=_help())
@disk_arguments
@disk_options
@click.option("--out", "outs", multiple=True, type=click.Path(dir_okay=False),
              help="Output PNG, or .html for the design report (repeatable). "
                   "[default: output/disk-<target>.png]")
@disk_output_options
@click.option("--report", is_flag=False, flag_value="auto", default=None, metavar="[PATH]",
              help="Sidecar JSON: lambda_par(R), intensity(R), grey(R), calibration, predicted shape.")
@click.option("--plot", is_flag=False, flag_value="auto", default=None, metavar="[PATH]",
              help="PNG plot of lambda_par(R), the map and the predicted profile.")
@click.option("--force", is_flag=True, help="Overwrite existing files.")
@click.pass_context
def disk(ctx, target, profile, outs, report, plot, force, **kwargs):
    speak_flags(ctx, [*disk_params(), *DISK_OUTPUT_PARAMS.values()])
    values = {"target": target, "profile": profile,
              **{k: kwargs.pop(k) for k in DISK_PARAMS if k in kwargs}}
    outs = [Path(p) for p in outs] or [Path("output") / f"disk-{target}.png"]
    write_disk(values, outs, kwargs, report=report, plot=plot, force=force,
               command=f"maskgen disk {target}")
