"""Shipped templates: list them, find one by name, copy it for editing.

The templates ship inside the package, in ``maskgen/data/templates`` (package data, so a
non-editable ``pip install .`` has them).  That folder is a byte-for-byte copy of the
repository's ``templates/`` without the device profiles (shipped separately in
``maskgen/data/devices``) and without scripts; ``tests/test_templates.py`` fails if
the two differ.  Edit ``templates/`` and copy it over::

    templates/                      maskgen/data/templates/
      cone.toml, anticone.toml, array.toml, bistrip.toml, snap.toml   (patterns)
      disk/fig5*.toml                                                 (grey-scale disks)
      sequences/*.toml                                                (projector sequences)
      data/*.csv                                                      (curves, profiles, demo
                                                                       calibration data)

A template is named by its file stem (``cone``, ``fig5a-ii-sphere``, ``three-shapes``);
a data file by its file name (``blob.csv``).  Templates name other files by paths
relative to themselves (a snap template's curve, a profile, a sequence's designs), so
:func:`copy_template` copies a template together with every file it refers to, laid
out as in the shipped folder, and the copy works as it is.

>>> [t.name for t in shipped_templates()][:2]
['anticone', 'array']
>>> find_template("cone").kind
'cone'
"""
from __future__ import annotations

import os
import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path, PurePosixPath

from maskgen.errors import TemplateError
from maskgen.fileio import atomic_write, plan_outputs

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: The shipped templates (package data).
TEMPLATE_ROOT = Path(__file__).resolve().parent / "data" / "templates"
#: Folders of the repository's ``templates/`` that are not copied into the package.
NOT_SHIPPED = ("devices",)
#: Keys of a pattern or disk template that name a file relative to the template.
_FILE_KEYS = ("input", "profile", "calibration")
#: Header keys of a sequence that name a file relative to the sequence.
_SEQUENCE_FILE_KEYS = ("geometry", "calibration", "flat")
_PREFIX = re.compile(r"^#\s*maskgen (?:template|sequence):\s*", re.I)
_CITATION = re.compile(r"\s*\(docs/[^)]*\)\.?\s*$")


@dataclass(frozen=True)
class Template:
    """A shipped template or data file.

    Attributes
    ----------
    name : str
        How to ask for it: a template's file stem, a data file's file name.
    relative : PurePosixPath
        Its path inside the templates folder (``disk/fig5a-ii-sphere.toml``).
    kind : str
        The pattern it builds (``cone``, ``snap``, ...), ``disk``, ``sequence``, or
        ``data`` for a data file.
    description : str
        What it makes, from its first comment line.
    """

    name: str
    relative: PurePosixPath
    kind: str
    description: str

    @property
    def path(self) -> Path:
        """The shipped file."""
        return TEMPLATE_ROOT.joinpath(*self.relative.parts)

    @property
    def is_data(self) -> bool:
        return self.kind == "data"


def _description(text: str) -> str:
    for line in text.splitlines():
        if line.startswith("#"):
            line = _CITATION.sub("", _PREFIX.sub("", line)).strip().lstrip("#").strip()
            return line.rstrip(".")
    return ""


def _kind(relative: PurePosixPath, data: dict) -> str:
    if relative.suffix != ".toml":
        return "data"
    if "step" in data:
        return "sequence"
    return str(data.get("pattern", "unknown"))


def _load(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise TemplateError(f"{path}: not valid TOML ({exc})") from None


@lru_cache(maxsize=1)
def _catalogue() -> tuple[Template, ...]:
    entries = []
    for path in sorted(TEMPLATE_ROOT.rglob("*")):
        if not path.is_file() or path.name.startswith("."):
            continue
        relative = PurePosixPath(path.relative_to(TEMPLATE_ROOT).as_posix())
        text = path.read_text(encoding="utf-8")
        data = _load(path) if relative.suffix == ".toml" else {}
        kind = _kind(relative, data)
        name = relative.name if kind == "data" else relative.stem
        entries.append(Template(name, relative, kind, _description(text)))
    return tuple(sorted(entries, key=lambda t: (t.is_data, t.name)))


def shipped_templates(*, data: bool = False) -> tuple[Template, ...]:
    """The shipped templates sorted by name; with ``data=True`` the data files too."""
    return tuple(t for t in _catalogue() if data or not t.is_data)


def find_template(name: str) -> Template:
    """The shipped template (or data file) called ``name``.

    ``name`` is a template's stem (``cone``) or a data file's name (``blob.csv``); its
    path inside the templates folder (``disk/fig5a-ii-sphere``, with or without
    ``.toml``) works too.

    Raises
    ------
    TemplateError
        No shipped template has that name; the message lists them.
    """
    text = str(name).strip().replace("\\", "/")
    for t in _catalogue():
        if text in (t.name, str(t.relative), str(t.relative.with_suffix(""))):
            return t
    known = ", ".join(t.name for t in shipped_templates())
    raise TemplateError(f"{name!r} is not a shipped template; shipped templates: {known} "
                        "(data files: 'maskgen templates')")


def _looks_like_path(text: str) -> bool:
    return text.endswith(".toml") or "/" in text or os.sep in text


def resolve_template(text: str | os.PathLike) -> Path:
    """The template file ``maskgen build`` reads for ``text``.

    An existing file, or anything that looks like a path (a ``.toml`` suffix or a
    folder separator), is taken as a path; otherwise ``text`` is the name of a
    shipped template (:func:`find_template`).

    Raises
    ------
    TemplateError
        ``text`` is neither a file nor the name of a shipped template.
    """
    path = Path(text)
    if path.exists() or _looks_like_path(os.fspath(text)):
        return path
    try:
        template = find_template(os.fspath(text))
    except TemplateError:
        known = ", ".join(t.name for t in shipped_templates())
        raise TemplateError(f"{os.fspath(text)!r} is neither a template file nor a shipped "
                            f"template ({known})") from None
    if template.is_data:
        raise TemplateError(f"{template.name} is a data file, not a template; "
                            f"'maskgen templates copy {template.name}' puts a copy here")
    return template.path


def _inside_root(base: Path, value: str, source: PurePosixPath, key: str) -> PurePosixPath:
    target = (base / value).resolve()
    try:
        return PurePosixPath(target.relative_to(TEMPLATE_ROOT).as_posix())
    except ValueError:
        raise TemplateError(f"shipped template {source}: {key}={value!r} points outside the "
                            "templates folder") from None


def _references(template: PurePosixPath) -> list[PurePosixPath]:
    """Files ``template`` names by relative path (designs of a sequence included)."""
    path = TEMPLATE_ROOT.joinpath(*template.parts)
    if template.suffix != ".toml":
        return []
    data = _load(path)
    values: list[tuple[str, object]] = []
    if "step" in data:
        values += [(k, data.get(k)) for k in _SEQUENCE_FILE_KEYS]
        device = data.get("device")
        if isinstance(device, str) and _looks_like_path(device):
            values.append(("device", device))
        for step in data.get("step", []):
            if isinstance(step, dict):
                values.append(("design", step.get("design")))
    else:
        values += [(k, data.get(k)) for k in _FILE_KEYS]
    out = []
    for key, value in values:
        if isinstance(value, str) and value != "demo" and not Path(value).is_absolute():
            ref = _inside_root(path.parent, value, template, key)
            out.append(ref)
            report = ref.with_suffix(".json")  # a grey disk PNG comes with its report
            if ref.suffix == ".png" and TEMPLATE_ROOT.joinpath(*report.parts).is_file():
                out.append(report)
    return out


def template_files(name: str) -> tuple[PurePosixPath, ...]:
    """The template ``name`` and every file it refers to, transitively, as paths inside
    the templates folder (the template first).

    Raises
    ------
    TemplateError
        For an unknown name, or a reference that is missing from the shipped folder.
    """
    first = find_template(name).relative
    order, todo = [first], [first]
    while todo:
        current = todo.pop()
        for ref in _references(current):
            if not TEMPLATE_ROOT.joinpath(*ref.parts).is_file():
                raise TemplateError(f"shipped template {current} refers to {ref}, which is "
                                    "not shipped")
            if ref not in order:
                order.append(ref)
                todo.append(ref)
    return tuple(order)


def copy_template(name: str, dest: str | os.PathLike = ".", *, force: bool = False) -> list[Path]:
    """Copy a shipped template, and every file it refers to, for editing.

    Parameters
    ----------
    name : str
        A shipped template or data file (:func:`find_template`).
    dest : path
        A folder (created if missing): the files land at their paths inside the
        templates folder, e.g. ``dest/disk/fig5a-ii-sphere.toml``, so their relative
        references keep working.  A path ending in ``.toml`` names the copy itself,
        for templates that refer to no other file.
    force : bool
        Replace existing files.

    Returns
    -------
    list of Path
        The files written, the template first.

    Raises
    ------
    TemplateError
        Unknown name, or a ``.toml`` destination for a template that refers to files.
    OutputExistsError
        A destination exists and ``force`` is false (nothing is written).
    """
    files = template_files(name)
    dest = Path(dest)
    if dest.suffix.lower() == ".toml" and not dest.is_dir():
        if len(files) > 1:
            others = ", ".join(str(f) for f in files[1:])
            raise TemplateError(f"{name} refers to {others} by relative path: give a folder "
                                f"as DEST, not {dest}")
        targets = [dest]
    else:
        targets = [dest.joinpath(*f.parts) for f in files]
    plan_outputs([("DEST", t) for t in targets], force=force)
    for relative, target in zip(files, targets):
        atomic_write(target, TEMPLATE_ROOT.joinpath(*relative.parts).read_bytes(), force=force)
    return targets
