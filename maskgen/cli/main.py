"""Entry point: the ``maskgen`` group, its error handling and its commands.

Library errors are turned into CLI errors here, once: any :class:`MaskgenError` or
click usage error prints one line ``maskgen: error: ...`` on stderr and exits 2.
Exit codes: 0 success, 1 a check that ran and failed, 2 bad input, 130 interrupted.
"""
from __future__ import annotations

import sys

import click

from maskgen import __version__
from maskgen.errors import MaskgenError

EXIT_FAILED_CHECK = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


def _fail(message: str, code: int) -> None:
    click.echo(f"maskgen: error: {' '.join(str(message).split())}", err=True)
    sys.exit(code)


class MaskgenGroup(click.Group):
    """A group whose errors are one line each (click's usual usage block is three)."""

    def main(self, *args, **kwargs):  # noqa: D401 - click API
        kwargs["standalone_mode"] = False
        try:
            rv = super().main(*args, **kwargs)
        except click.exceptions.NoArgsIsHelpError as exc:
            click.echo(exc.ctx.get_help() if exc.ctx else str(exc))
            sys.exit(0)
        except click.UsageError as exc:
            _fail(exc.format_message(), EXIT_BAD_INPUT)
        except click.ClickException as exc:
            _fail(exc.format_message(), EXIT_BAD_INPUT)
        except MaskgenError as exc:
            _fail(str(exc), EXIT_BAD_INPUT)
        except (click.Abort, KeyboardInterrupt):
            click.echo("maskgen: interrupted; files already written are complete", err=True)
            sys.exit(EXIT_INTERRUPTED)
        except OSError as exc:
            _fail(f"{exc.filename or ''}: {exc.strerror or exc}", EXIT_BAD_INPUT)
        sys.exit(rv if isinstance(rv, int) else 0)


@click.group(cls=MaskgenGroup, context_settings={"help_option_names": ["-h", "--help"],
                                                "max_content_width": 100})
@click.version_option(__version__, "--version", prog_name="maskgen")
def cli() -> None:
    """Illumination masks that shape-program liquid crystal elastomer sheets.

    Lengths are millimetres in the sample plane; the director is along x.

    \b
    Example:
      maskgen cone --lambda 0.9 --out output/cone.svg
    """


def _register() -> None:
    from maskgen.cli import build, calibrate, check, disk, frames, patterns, projector, relax, templates

    for command in patterns.COMMANDS:
        cli.add_command(command)
    cli.add_command(check.check)
    cli.add_command(build.build)
    cli.add_command(calibrate.calibrate)
    cli.add_command(disk.disk)
    cli.add_command(projector.projector)
    cli.add_command(frames.frames)
    cli.add_command(relax.relax)
    cli.add_command(templates.templates)


_register()


def main() -> None:
    cli.main(prog_name="maskgen")
