"""``maskgen templates [copy NAME [DEST]]``: list the shipped templates, copy one to edit."""
from __future__ import annotations

import click

from maskgen.templates import copy_template, shipped_templates


@click.group(invoke_without_command=True, help="""List the templates shipped with maskgen, one a line:
name, kind (the pattern it builds, disk, sequence, or data) and what it makes.

Build one as it is with 'maskgen build NAME' (a sequence: 'maskgen frames'), or put an
editable copy in place with 'maskgen templates copy NAME'.

\b
Examples:
  maskgen templates
  maskgen templates copy cone
  maskgen build cone --out output/ --lambda 0.85""")
@click.pass_context
def templates(ctx: click.Context) -> None:
    if ctx.invoked_subcommand is not None:
        return
    entries = shipped_templates(data=True)
    width = max(len(t.name) for t in entries)
    kinds = max(len(t.kind) for t in entries)
    for t in entries:
        click.echo(f"{t.name:<{width}}  {t.kind:<{kinds}}  {t.description}")


@templates.command(help="""Copy a shipped template (or data file) for editing.

DEST is a folder (default: the current one). The template lands at its path in the
shipped templates folder, together with every file it refers to (a snap template's
curve, a profile, a sequence's designs), so its relative paths keep working: e.g.
'copy fig5a-iii-profile' writes disk/fig5a-iii-profile.toml and data/wavy_profile.csv.
A DEST ending in .toml names the copy of a template that refers to no other file.
Existing files are never replaced without --force; nothing is written if one exists.

\b
Examples:
  maskgen templates copy cone
  maskgen templates copy three-shapes my-run/
  maskgen templates copy cone my-cone.toml""")
@click.argument("name")
@click.argument("dest", required=False, default=".", type=click.Path())
@click.option("--force", is_flag=True, help="Replace existing files.")
def copy(name: str, dest: str, force: bool) -> None:
    for path in copy_template(name, dest, force=force):
        click.echo(f"wrote {path}")
