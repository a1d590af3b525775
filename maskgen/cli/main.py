"""Entry point: the ``maskgen`` group, its error handling and its commands.

Library errors are turned into CLI errors here, once (:data:`EXIT_CODES`): any
:class:`MaskgenError`, click usage error or OS error prints one line
``maskgen: error: ...`` on stderr and exits with its code.  Where a parameter came
from the command line the message names it by its flag (``--lambda=-0.5``, not the
API's ``lambda_par=-0.5``): commands list those parameters with
:func:`maskgen.cli.options.speak_flags`.
Exit codes: 0 success, 1 a check that ran and failed, 2 bad input, 130 interrupted.
"""
from __future__ import annotations

import re
import sys

import click

from maskgen import __version__
from maskgen.errors import MaskgenError
from maskgen.params import render_names

EXIT_FAILED_CHECK = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130

#: Errors -> exit codes, the first match wins; everything else is a traceback (a bug).
EXIT_CODES: tuple[tuple[type[BaseException], int], ...] = (
    (click.UsageError, EXIT_BAD_INPUT),
    (click.ClickException, EXIT_BAD_INPUT),
    (MaskgenError, EXIT_BAD_INPUT),
    (OSError, EXIT_BAD_INPUT),
    (MemoryError, EXIT_BAD_INPUT),  # an allocation past every estimate (maskgen.resources)
)
_LEADING_NAME = re.compile(r"^([a-z_][a-z0-9_]*)=")


def message(exc: BaseException, flags: dict | None = None) -> str:
    """The one-line message of ``exc``, its parameters spelled as ``flags`` say."""
    if isinstance(exc, click.ClickException):
        return exc.format_message()
    if isinstance(exc, OSError) and not isinstance(exc, MaskgenError):
        return f"{exc.filename or ''}: {exc.strerror or exc}"
    if isinstance(exc, MemoryError):
        return (f"out of memory ({exc or 'an allocation failed'}); use smaller inputs, or set "
                "maskgen --max-memory SIZE to the memory this machine can give")
    flags = flags or {}
    text = render_names(exc, flags)
    if not hasattr(exc, "named_message"):
        m = _LEADING_NAME.match(text)  # the house style: "name=value must be ..."
        if m and m.group(1) in flags:
            text = flags[m.group(1)] + text[m.end(1):]
    for name, flag in flags.items():
        if name.endswith("=True"):
            text = text.replace(f"pass {name}", f"pass {flag}")
    return text


def _fail(message: str, code: int) -> None:
    click.echo(f"maskgen: error: {' '.join(str(message).split())}", err=True)
    sys.exit(code)


class MaskgenGroup(click.Group):
    """A group whose errors are one line each (click's usual usage block is three)."""

    def invoke(self, ctx):  # noqa: D401 - click API
        try:
            return super().invoke(ctx)
        except MaskgenError as exc:  # the command's context is gone after this frame
            from maskgen.cli.options import FLAGS_KEY

            exc.cli_flags = dict(ctx.meta.get(FLAGS_KEY, {}))
            raise

    def main(self, *args, **kwargs):  # noqa: D401 - click API
        kwargs["standalone_mode"] = False
        try:
            rv = super().main(*args, **kwargs)
        except click.exceptions.NoArgsIsHelpError as exc:
            click.echo(exc.ctx.get_help() if exc.ctx else str(exc))
            sys.exit(0)
        except (click.Abort, KeyboardInterrupt):
            click.echo("maskgen: interrupted; files already written are complete", err=True)
            sys.exit(EXIT_INTERRUPTED)
        except tuple(kind for kind, _ in EXIT_CODES) as exc:
            code = next(code for kind, code in EXIT_CODES if isinstance(exc, kind))
            _fail(message(exc, getattr(exc, "cli_flags", None)), code)
        sys.exit(rv if isinstance(rv, int) else 0)


@click.group(cls=MaskgenGroup, context_settings={"help_option_names": ["-h", "--help"],
                                                "max_content_width": 100})
@click.version_option(__version__, "--version", prog_name="maskgen")
@click.option("--max-memory", "max_memory", default=None, envvar="MASKGEN_MAX_MEMORY",
              metavar="SIZE", help="Refuse any step estimated to need more memory than this, "
              "e.g. 2G or 512M (also $MASKGEN_MAX_MEMORY). [default: half the physical RAM, or "
              "80% of a cgroup or ulimit -v limit, whichever is less]")
@click.pass_context
def cli(ctx, max_memory) -> None:
    """Illumination masks that shape-program liquid crystal elastomer sheets.

    Lengths are millimetres in the sample plane; the director is along x.

    \b
    Example:
      maskgen cone --lambda 0.9 --out output/cone.svg
    """
    from maskgen.resources import memory_budget

    ctx.with_resource(memory_budget(max_memory))


#: Commands imported when first asked for (name -> module, attribute): a command pays only
#: for its own imports (the calibration and disk modules pull in scipy, about 0.3 s).
LAZY_COMMANDS = {name: (f"maskgen.cli.{name}", name) for name in
                 ("check", "build", "calibrate", "disk", "projector", "frames", "relax", "templates",
                  "design")}


def _lazy_list(self, ctx):
    _register()
    return sorted(set(click.Group.list_commands(self, ctx)) | set(LAZY_COMMANDS))


def _lazy_get(self, ctx, name):
    command = click.Group.get_command(self, ctx, name)
    if command is None and name in LAZY_COMMANDS:
        import importlib

        module, attribute = LAZY_COMMANDS[name]
        command = getattr(importlib.import_module(module), attribute)
        self.add_command(command, name)
    elif command is None:   # a pattern command: the registry is imported only now (~1 s)
        _register()
        command = click.Group.get_command(self, ctx, name)
    return command


MaskgenGroup.list_commands = _lazy_list
MaskgenGroup.get_command = _lazy_get


def _register() -> None:
    """Add the pattern commands (once; ``maskgen relax`` and the other lazy commands
    never import the pattern registry unless they need it)."""
    if getattr(_register, "done", False):
        return
    _register.done = True
    from maskgen.cli import patterns

    for command in patterns.commands():
        if command.name not in cli.commands:
            cli.add_command(command)


def main() -> None:
    cli.main(prog_name="maskgen")
