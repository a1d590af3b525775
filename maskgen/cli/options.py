"""Options shared by several commands, as reusable decorators (rasterio-style).

Pattern, disk and output options are generated from the library's parameter tables
(:class:`maskgen.params.Param` rows in the pattern and disk-target registries and the
rendering options), so a parameter has one name, type, range and help text everywhere.
A command records which parameters the command line set (:func:`speak_flags`); the
error handler in :mod:`maskgen.cli.main` then names them by their flags.
"""
from __future__ import annotations

import math
from typing import Iterable, Mapping

import click

from maskgen.params import Param

#: ``ctx.meta`` key under which a command lists ``{parameter name: flag}``.
FLAGS_KEY = "maskgen.flags"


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


def display_flag(p: Param) -> str:
    """The flag as a user types it: ``--clip`` for ``--clip/--no-clip``."""
    return p.cli_flag.split("/")[0]


def _default_text(p: Param) -> str:
    if p.default is None:
        return ""
    if p.kind is bool:
        on, _, off = p.cli_flag.partition("/")
        return f" [default: {(on if p.default else off).lstrip('-')}]"
    return f" [default: {p.default:g}]" if isinstance(p.default, float) else f" [default: {p.default}]"


def _range_text(p: Param) -> str:
    """`` [range: 1-200]`` for a count, `` [range: > 0 to 10000 mm]`` for a bounded number."""
    if p.choices or p.kind not in (int, float) or p.low is None or p.high is None:
        return ""
    if p.kind is int:
        return f" [range: {int(p.low)}-{int(p.high)}]"
    unit = f" {p.unit}" if p.unit else ""
    low = f"> {p.low:g}" if p.low_open else f"{p.low:g}"
    high = f"< {p.high:g}" if p.high_open else f"{p.high:g}"
    return f" [range: {low} to {high}{unit}]"


def param_option(p: Param, *, help: str | None = None, show_default: bool = True):
    """A click option for ``p``: its flag, type (choices, int, float, text), help with the
    allowed range, and ``None`` as default (not given: the library's default applies)."""
    text = ((help if help is not None else p.help) + _range_text(p)
            + (_default_text(p) if show_default else ""))
    if p.kind is bool:
        return click.option(p.cli_flag, p.name, default=None, help=text)
    if p.choices and p.kind is int:
        return click.option(p.cli_flag, p.name, type=click.Choice([str(c) for c in p.choices]),
                            default=None, help=text,
                            callback=lambda ctx, param, value: None if value is None else int(value))
    if p.choices:
        kind = click.Choice(list(p.choices))
    elif p.kind is int:
        kind = int
    elif p.kind is float:
        kind = float
    else:
        kind = str
    return click.option(p.cli_flag, p.name, type=kind, default=None, metavar=p.metavar, help=text)


def params_options(params: Iterable[Param], **kwargs):
    """Options for every row of ``params``, in order."""
    return _stack(*(param_option(p, **kwargs) for p in params))


def pattern_options(pattern):
    """The options of a registered pattern (:class:`maskgen.patterns.registry.Pattern`)."""
    return params_options(pattern.params)


def merged_pattern_params() -> list[Param]:
    """Every pattern parameter once, for ``maskgen build``: its help says which patterns
    take it; choices are the union of theirs."""
    from dataclasses import replace

    from maskgen.patterns.registry import patterns

    seen: dict[str, tuple[Param, list[str]]] = {}
    for pattern in patterns():
        for p in pattern.params:
            first, users = seen.setdefault(p.name, (p, []))
            users.append(pattern.name)
            if p.choices and first.choices != p.choices:
                union = tuple(dict.fromkeys((*first.choices, *p.choices)))
                seen[p.name] = (replace(first, choices=union), users)
    every = len(patterns())
    out = []
    for p, users in seen.values():
        where = "" if len(users) == every else f" ({', '.join(users)})"
        out.append(replace(p, help=p.help.rstrip(".") + where + ".", default=None))
    return out


def output_option_list() -> list:
    from maskgen.render.formats import formats
    from maskgen.render.options import RENDER_PARAMS

    masks = " ".join(f.extension for f in formats(masks_only=True))
    report = [f for f in formats() if not f.mask]
    extra = f", or {' '.join(f.extension for f in report)} for the design report" if report else ""
    return [
        click.option("--out", "outs", multiple=True, type=click.Path(dir_okay=True),
                     help=f"Output file (repeatable); the format comes from the extension: "
                          f"{masks}{extra}. [default: output/<pattern>.svg]"),
        *(param_option(p) for p in RENDER_PARAMS.values()),
        click.option("--report", is_flag=False, flag_value="auto", default=None, metavar="[PATH]",
                     help="Also write a JSON report (parameters, theta, Omega, tips, areas); "
                          "bare --report puts it beside the first output as <name>.json."),
        click.option("--force", is_flag=True, default=False, help="Overwrite existing files."),
    ]


def output_options(f):
    """``--out``, the rendering options (:data:`maskgen.render.options.RENDER_PARAMS`),
    ``--report`` and ``--force``."""
    return _stack(*output_option_list())(f)


def disk_params() -> list[Param]:
    """The disk parameters the ``disk`` options take (``target`` and ``profile`` are
    arguments)."""
    from maskgen.disk.registry import DISK_PARAMS

    return [p for p in DISK_PARAMS.values() if p.name not in ("target", "profile")]


def disk_arguments(f):
    """``TARGET [PROFILE]``: the registered disk targets, and a profile CSV."""
    from maskgen.disk.registry import target_names

    return _stack(click.argument("target", type=click.Choice(list(target_names()))),
                  click.argument("profile", required=False, type=click.Path(dir_okay=False)))(f)


def disk_options(f):
    """The disk parameters as options (:data:`maskgen.disk.registry.DISK_PARAMS`)."""
    return params_options(disk_params())(f)


def disk_output_options(f):
    """The grey map's raster options (:data:`maskgen.disk.calibrated.DISK_OUTPUT_PARAMS`)."""
    from maskgen.disk.calibrated import DISK_OUTPUT_PARAMS

    return params_options(DISK_OUTPUT_PARAMS.values())(f)


def parser(name: str, *decorators) -> click.Command:
    """A command that only parses (``maskgen relax`` reads its scene with one)."""
    def noop(**kwargs):
        return kwargs
    return click.command(name, add_help_option=False)(_stack(*decorators)(noop))


def speak_flags(ctx: click.Context, params: Iterable[Param], extra: Mapping[str, str] = ()) -> None:
    """Tell the error handler that these parameters came from the command line: its
    messages name them by their flags (``--lambda=-0.5`` rather than ``lambda_par=-0.5``)."""
    flags = ctx.meta.setdefault(FLAGS_KEY, {})
    for p in params:
        flags[p.name] = display_flag(p)
        if p.kind is bool:
            flags[f"{p.name}=True"] = display_flag(p)
    flags.update(dict(extra))


def director_options(f):
    """``--director``, ``--center``, ``--director-dpi`` (docs/director.md §1); the command
    gets ``director`` (text or None), ``center`` (text) and ``director_dpi``."""
    return _stack(
        click.option("--director", default=None, metavar="x|azimuthal|radial|spiral:ANGLE|FILE",
                     help="Director field: x (monodomain), azimuthal, radial, spiral:ANGLE (deg "
                          "from radial), a CSV grid x_mm,y_mm,angle_deg, or a 16-bit angle image "
                          "(with --director-dpi). [default: the file's, else x]"),
        click.option("--center", default="0,0", show_default=True, metavar="X,Y",
                     help="Centre of an azimuthal, radial or spiral director (or of a director "
                          "image), mm."),
        click.option("--director-dpi", type=FiniteRange(1, 1e6), default=None,
                     help="Resolution of a director image, dots per inch."),
    )(f)


def director_from_options(director, center, director_dpi):
    """The :class:`~maskgen.director.DirectorField` the options name (None: not given)."""
    if director is None:
        return None
    from maskgen.director.field import parse_center, parse_director

    return parse_director(director, center_mm=parse_center(center), dpi=director_dpi)
