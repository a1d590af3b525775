"""``--sweep PARAM=v1,v2,...``: run one command over a grid of parameter values with Dask.

Each case is the same command line with the swept options set to one combination
(the Cartesian product over every ``--sweep``), its outputs redirected into a folder
of its own, ``<sweep root>/case-NNN/``; the cases run on a ``dask.distributed``
cluster -- an in-process ``LocalCluster`` (threads) by default, or the scheduler at
``--scheduler ADDRESS`` (workers must have maskgen installed) -- and a summary table
(``summary.csv``, ``summary.json``) lists each case's values, exit code, wall time and
the headline numbers of its report.  Dask is imported only when a sweep runs.

A PARAM is a long option of the command (``thickness``, ``mesh-size``) or, for
``maskgen relax``, an option of its scene (``lambda`` for ``cone``): the value
replaces any the command line gave.  A TOML file (``--sweep cases.toml``) with
``[sweep] PARAM = [v1, v2]`` tables does the same.
"""
from __future__ import annotations

import csv
import io
import itertools
import json
import time
from pathlib import Path
from typing import Any, Sequence

import click

from maskgen.errors import MaskgenError

#: ``ctx.meta`` key holding the command's raw arguments (:class:`SweepCommand`).
RAW_ARGS_KEY = "maskgen.raw_args"
#: Options whose values are output paths: redirected into the case's folder.
OUTPUT_OPTIONS = ("out", "outs", "report", "plot", "error_map", "mesh_out", "frames")
#: Report keys copied into the summary table when present.
SUMMARY_KEYS = ("status", "rms_rel", "max_rel", "rms_mm", "max_mm", "nit", "nfev", "energy",
                "stretch_energy", "bend_energy", "shape_error_rel", "wall_time_s")


class SweepError(MaskgenError, ValueError):
    """A --sweep specification that cannot be run."""


class SweepCommand(click.Command):
    """A click command that keeps its raw arguments (a sweep re-runs them per case)."""

    def parse_args(self, ctx, args):
        ctx.meta[RAW_ARGS_KEY] = list(args)
        return super().parse_args(ctx, args)


def sweep_options(f):
    """``--sweep`` (repeatable) and ``--scheduler`` for a :class:`SweepCommand`."""
    f = click.option("--scheduler", default=None, metavar="ADDRESS",
                     help="Dask scheduler for --sweep (e.g. tcp://10.0.0.5:8786). "
                          "[default: an in-process local cluster]")(f)
    return click.option("--sweep", "sweep", multiple=True, metavar="PARAM=V1,V2,...",
                        help="Run the command once per value (repeat for a grid; or a TOML "
                             "file with a [sweep] table), one folder per case and a summary "
                             "table, through dask.distributed.")(f)


def parse_sweep(specs: Sequence[str]) -> list[tuple[str, list[str]]]:
    """``[(param, [values...]), ...]`` from ``PARAM=v1,v2`` texts or TOML files."""
    out: list[tuple[str, list[str]]] = []
    for spec in specs:
        if spec.endswith(".toml") and "=" not in spec:
            from maskgen.template_values import tomllib

            try:
                table = tomllib.loads(Path(spec).read_text(encoding="utf-8")).get("sweep")
            except (OSError, tomllib.TOMLDecodeError) as exc:
                raise SweepError(f"sweep={spec!r}: cannot read it ({exc})") from None
            if not isinstance(table, dict) or not table:
                raise SweepError(f"sweep={spec!r}: needs a [sweep] table of PARAM = [values]")
            for name, vals in table.items():
                vals = vals if isinstance(vals, list) else [vals]
                out.append((str(name), [str(v) for v in vals]))
            continue
        name, eq, rest = spec.partition("=")
        values = [v.strip() for v in rest.split(",") if v.strip()]
        if not eq or not name.strip() or not values:
            raise SweepError(f"sweep={spec!r} must be PARAM=V1,V2,... (or a .toml file)")
        out.append((name.strip().lstrip("-"), values))
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise SweepError(f"sweep: a parameter is swept twice ({', '.join(names)})")
    if not out:
        raise SweepError("sweep: nothing to sweep")
    n_cases = 1
    for _, vals in out:
        n_cases *= len(vals)
    if n_cases > 10_000:
        raise SweepError(f"sweep: {n_cases} cases is more than 10000")
    return out


def _option_table(command: click.Command) -> dict[str, click.Option]:
    table = {}
    for p in command.params:
        if isinstance(p, click.Option):
            for flag in (*p.opts, *p.secondary_opts):
                table[flag] = p
    return table


def _takes_value(opt: click.Option) -> str:
    """``"no"`` (flag), ``"optional"`` (``--report [PATH]``) or ``"yes"``."""
    if opt.is_flag and not getattr(opt, "_flag_needs_value", False):
        return "no"
    if getattr(opt, "_flag_needs_value", False):
        return "optional"
    return "yes"


def _split(command: click.Command, raw: list[str], interspersed: bool = True):
    """Raw args -> ``(tokens: list of (option or None, flag, value or None)), tail``.

    ``tail`` is what follows the first positional argument of a command that takes no
    interspersed arguments (a relax scene), kept verbatim.
    """
    table = _option_table(command)
    tokens, tail, k = [], [], 0
    while k < len(raw):
        arg = raw[k]
        flag, eq, inline = arg.partition("=")
        opt = table.get(flag) if arg.startswith("--") else table.get(arg)
        if opt is None:
            if not interspersed and not arg.startswith("-"):
                tail = raw[k:]
                break
            tokens.append((None, arg, None))
            k += 1
            continue
        kind = _takes_value(opt)
        if eq:
            tokens.append((opt, flag, inline))
            k += 1
        elif kind == "yes" and k + 1 < len(raw):
            tokens.append((opt, flag, raw[k + 1]))
            k += 2
        elif kind == "optional" and k + 1 < len(raw) and not raw[k + 1].startswith("-"):
            tokens.append((opt, flag, raw[k + 1]))
            k += 2
        else:
            tokens.append((opt, flag, None))
            k += 1
    return tokens, tail


def case_arguments(command: click.Command, raw: list[str], case: dict[str, str],
                   folder: Path, interspersed: bool = True) -> list[str]:
    """The argument list of one case (sweep options removed, outputs in ``folder``).

    ``interspersed`` is the command context's ``allow_interspersed_args`` (False: the
    first positional argument starts a scene, kept verbatim but for swept options).
    """
    table = _option_table(command)
    tokens, tail = _split(command, raw, interspersed)
    swept_own, swept_scene = {}, {}
    for name, value in case.items():
        opt = table.get("--" + name) or table.get("--" + name.replace("_", "-"))
        if opt is not None:
            swept_own[opt.name] = ("--" + name if "--" + name in table
                                   else "--" + name.replace("_", "-"), value)
        elif tail:
            swept_scene[name] = value
        else:
            raise SweepError(f"sweep: {name!r} is not an option of 'maskgen {command.name}' "
                             f"(options: {', '.join(sorted(f for f in table if f.startswith('--')))})")
    args: list[str] = []
    for opt, flag, value in tokens:
        if opt is not None and opt.name in ("sweep", "scheduler"):
            continue
        if opt is not None and opt.name in swept_own:
            continue
        if opt is not None and opt.name in OUTPUT_OPTIONS and value is not None:
            value = str(folder / Path(value).name)
        args.append(flag)
        if value is not None:
            args.append(value)
    for flag, value in swept_own.values():
        args += [flag, value]
    if tail:
        scene, k = [], 0
        while k < len(tail):
            name = tail[k][2:].partition("=")[0] if tail[k].startswith("--") else None
            if name in swept_scene or (name and name.replace("-", "_") in swept_scene):
                k += 1 if "=" in tail[k] else 2
                continue
            scene.append(tail[k])
            k += 1
        for name, value in swept_scene.items():
            scene += ["--" + name, value]
        args += scene
    return args


def _output_paths(command: click.Command, raw: list[str], interspersed: bool) -> list[Path]:
    tokens, _ = _split(command, raw, interspersed)
    return [Path(v) for opt, _, v in tokens if opt is not None and opt.name in ("out", "outs")
            and v is not None]


def run_case(command_name: str, args: list[str], folder: str) -> dict:
    """Run ``maskgen <command_name> <args>`` in this process (a Dask worker); its exit
    code and wall time.  Its messages go to the worker's stderr (cases running side by
    side in threads interleave there; the exit code and report say how each ended)."""
    from maskgen.cli.main import cli

    Path(folder).mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    code = 0
    try:
        cli.main(args=[command_name, *args], prog_name="maskgen")
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    return {"exit_code": code, "wall_s": time.perf_counter() - t0}


def _report_numbers(folder: Path) -> dict:
    found: dict[str, Any] = {}
    for path in sorted(folder.glob("*.json")):
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if not isinstance(data, dict):
            continue
        for section in (data, data.get("summary"), data.get("result"), data.get("relax")):
            if isinstance(section, dict):
                for key in SUMMARY_KEYS:
                    if key in section and key not in found and not isinstance(section[key], (dict, list)):
                        found[key] = section[key]
    return found


def run_sweep(ctx: click.Context, specs: Sequence[str], scheduler: str | None,
              default_root: str) -> int:
    """Run the sweep of the current command; print and write the summary; exit code.

    The exit code is the largest of the cases' (0 when all succeeded).
    """
    command = ctx.command
    raw = list(ctx.meta.get(RAW_ARGS_KEY, ()))
    grid = parse_sweep(specs)
    interspersed = ctx.allow_interspersed_args
    outs = _output_paths(command, raw, interspersed)
    root = (outs[0].parent / f"{outs[0].stem}-sweep") if outs else Path(default_root)
    names = [n for n, _ in grid]
    cases = [dict(zip(names, combo)) for combo in itertools.product(*(v for _, v in grid))]
    jobs = []
    for k, case in enumerate(cases):
        folder = root / f"case-{k:03d}"
        jobs.append((case, folder, case_arguments(command, raw, case, folder, interspersed)))
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise SweepError("--sweep needs dask.distributed: pip install 'dask[distributed]'") from None
    click.echo(f"sweep: {len(cases)} cases of maskgen {command.name} into {root}/ on "
               f"{scheduler or 'a local in-process cluster'}", err=True)
    root.mkdir(parents=True, exist_ok=True)
    if scheduler:
        client, cluster = Client(scheduler), None
    else:
        cluster = LocalCluster(processes=False, n_workers=1, threads_per_worker=2,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [client.submit(run_case, command.name, args, str(folder), pure=False)
                   for _, folder, args in jobs]
        results = client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    rows = []
    for (case, folder, args), res in zip(jobs, results):
        row = {"case": folder.name, **case, "exit_code": res["exit_code"],
               "wall_s": round(res["wall_s"], 3), **_report_numbers(folder)}
        (folder / "case.json").write_text(json.dumps(
            {"command": ["maskgen", command.name, *args], **row},
            indent=2, default=str), encoding="utf-8")
        rows.append(row)
    columns = list(dict.fromkeys(k for row in rows for k in row))
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns)
    writer.writeheader()
    writer.writerows(rows)
    (root / "summary.csv").write_text(buf.getvalue(), encoding="utf-8")
    (root / "summary.json").write_text(json.dumps(rows, indent=2, default=str), encoding="utf-8")
    widths = {c: max(len(c), *(len(_fmt(r.get(c))) for r in rows)) for c in columns}
    click.echo("  ".join(c.ljust(widths[c]) for c in columns))
    for r in rows:
        click.echo("  ".join(_fmt(r.get(c)).ljust(widths[c]) for c in columns))
    click.echo(f"summary: {root / 'summary.csv'}", err=True)
    return max(r["exit_code"] for r in rows)


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return "" if v is None else str(v)
