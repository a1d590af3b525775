"""The pattern commands (``maskgen cone``, ``anticone``, ...): one per registered pattern,
generated from the registry (:mod:`maskgen.patterns.registry`) -- options, help and
example come from the pattern's parameter table."""
from __future__ import annotations

from pathlib import Path

import click

from maskgen.cli.options import output_options, pattern_options, speak_flags
from maskgen.cli.outputs import write_pattern
from maskgen.render.options import RENDER_PARAMS


def _help(text: str, example: str) -> str:
    return f"{text}\n\n\b\nExample:\n  {example}"


def _command(pattern) -> click.Command:
    @click.pass_context
    def run(ctx, outs, report, force, **kwargs):
        speak_flags(ctx, [*pattern.params, *RENDER_PARAMS.values()])
        output_values = {k: kwargs.pop(k) for k in RENDER_PARAMS}
        outs = [Path(p) for p in outs] or [Path("output") / f"{pattern.name}.svg"]
        write_pattern(pattern.name, kwargs, outs, output_values, report=report, force=force,
                      command=f"maskgen {pattern.name}")

    run.__name__ = pattern.name.replace("-", "_")
    return click.command(pattern.name, help=_help(pattern.summary, pattern.example))(
        pattern_options(pattern)(output_options(run)))


def commands() -> list[click.Command]:
    """A command for every registered pattern, in registration order."""
    from maskgen.patterns.registry import patterns

    return [_command(p) for p in patterns()]
