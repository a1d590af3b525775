"""What a template says: its pattern (or ``pattern = "disk"``), values and ``[output]``
table, checked against the registries; ``--set KEY=VALUE`` overrides.

(:mod:`maskgen.templates` lists, finds and copies the shipped templates; this module
reads one.)  The keys a template takes come from the registries: a pattern's parameter
table (:mod:`maskgen.patterns.registry`), the disk parameters
(:mod:`maskgen.disk.registry`), the rendering options
(:data:`maskgen.render.options.RENDER_PARAMS`,
:data:`maskgen.disk.calibrated.DISK_OUTPUT_PARAMS`).  Values come back under their API
names (``lambda`` is read as ``lambda_par``); files they name are made relative to the
template.  Sequences of exposures (``[[step]]`` tables) are ``maskgen frames``' and are
refused here with a pointer there.

>>> from maskgen.templates import find_template
>>> t = load_template(find_template("cone").path)
>>> t.pattern, t.values["lambda_par"], t.output["formats"]
('cone', 0.9, ['svg', 'png'])
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Mapping, NamedTuple

from maskgen.errors import TemplateError
from maskgen.params import Param, spellings

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Keys naming files, read relative to the template ("demo" is the shipped calibration).
FILE_KEYS = ("input", "profile", "calibration")
#: [output] keys besides the rendering options.
PATTERN_OUTPUT_EXTRA = ("formats", "name", "report")
DISK_OUTPUT_EXTRA = ("name", "report", "plot")


class TemplateValues(NamedTuple):
    """A loaded template: its pattern (or ``"disk"``), values and ``[output]`` table."""

    pattern: str
    values: dict
    output: dict


def kinds() -> tuple[str, ...]:
    """What ``pattern =`` may say: every registered pattern, and ``disk``."""
    from maskgen.patterns.registry import pattern_names

    return (*pattern_names(), "disk")


def parameters(pattern: str) -> dict[str, Param]:
    """The parameter table of ``pattern`` (a registered pattern or ``"disk"``)."""
    if pattern == "disk":
        from maskgen.disk.registry import DISK_PARAMS

        return DISK_PARAMS
    from maskgen.patterns.registry import get_pattern

    p = get_pattern(pattern)
    return {k: p.param(k) for k in p.keys}


def output_parameters(pattern: str) -> dict[str, Param]:
    """The rendering options an ``[output]`` table of ``pattern`` may set."""
    if pattern == "disk":
        from maskgen.disk.calibrated import DISK_OUTPUT_PARAMS

        return DISK_OUTPUT_PARAMS
    from maskgen.render.options import RENDER_PARAMS

    return RENDER_PARAMS


def template_keys(pattern: str) -> tuple[str, ...]:
    """Every key a template of ``pattern`` may hold (older spellings included)."""
    return spellings(parameters(pattern))


def output_keys(pattern: str) -> tuple[str, ...]:
    """Every key of an ``[output]`` table of ``pattern``."""
    extra = DISK_OUTPUT_EXTRA if pattern == "disk" else PATTERN_OUTPUT_EXTRA
    return (*output_parameters(pattern), *extra)


def canonical_values(pattern: str, values: Mapping[str, Any], where: str) -> dict:
    """``values`` under their API names; unknown keys and a key spelled twice refused."""
    params = parameters(pattern)
    rename = {a: p.name for p in params.values() for a in p.aliases}
    unknown = sorted(k for k in values if k not in params and k not in rename)
    if unknown:
        raise TemplateError(f"{where}: unknown key(s) {', '.join(unknown)} for pattern {pattern!r}; "
                            f"allowed: {', '.join(params)}")
    out: dict = {}
    for key, value in values.items():
        name = rename.get(key, key)
        if name in out:
            raise TemplateError(f"{where}: {name} is given twice ({name} and "
                                f"{', '.join(a for a in params[name].aliases if a in values)})")
        out[name] = value
    return out


def parse_set(items: tuple[str, ...] | list[str]) -> dict:
    """``KEY=VALUE`` overrides, VALUE read as a TOML value (a bare word as a string).

    >>> parse_set(["size=12", "join=straight", "lit-side='left'"])
    {'size': 12, 'join': 'straight', 'lit_side': 'left'}
    """
    out = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key:
            raise TemplateError(f"--set {item!r} must be KEY=VALUE")
        try:
            out[key] = tomllib.loads(f"v = {raw.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = raw.strip()
    return out


def read_toml(path: Path) -> dict:
    """A TOML file as a dict, with one-line errors."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise TemplateError(f"{path}: no such template") from None
    except IsADirectoryError:
        raise TemplateError(f"{path}: is a folder, not a template") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise TemplateError(f"{path}: not valid TOML ({exc})") from None


def load_template(path: str | Path) -> TemplateValues:
    """The pattern, values (API names) and ``[output]`` table of a template TOML.

    Unknown keys are refused naming the allowed ones; a sequence (``[[step]]``) is
    refused with a pointer to ``maskgen frames``.
    """
    path = Path(path)
    data = read_toml(path)
    if "step" in data:
        raise TemplateError(f"{path} is a sequence of exposures ([[step]] tables), not a "
                            f"design: render it with `maskgen frames {path}`")
    pattern = data.pop("pattern", None)
    if pattern not in kinds():
        raise TemplateError(f"{path}: pattern={pattern!r} must be one of {', '.join(kinds())}")
    output = data.pop("output", {})
    if not isinstance(output, dict):
        raise TemplateError(f"{path}: [output] must be a table")
    allowed_out = output_keys(pattern)
    unknown = sorted(set(output) - set(allowed_out))
    if unknown:
        raise TemplateError(f"{path}: unknown key(s) in [output]: {', '.join(unknown)}; "
                            f"allowed: {', '.join(sorted(allowed_out))}")
    values = canonical_values(pattern, data, str(path))
    for key in FILE_KEYS:  # files named relative to the template
        value = values.get(key)
        if isinstance(value, str) and value != "demo" and not Path(value).is_absolute():
            values[key] = str(path.parent / value)
    return TemplateValues(pattern, values, output)


def split_overrides(pattern: str, sets: Mapping[str, Any], where: str = "--set"
                    ) -> tuple[dict, dict]:
    """``(values, output values)`` of ``--set`` overrides (API names); unknown keys refused."""
    keys, out_keys = set(template_keys(pattern)), set(output_parameters(pattern))
    bad = sorted(k for k in sets if k not in keys and k not in out_keys)
    if bad:
        what = "a disk template" if pattern == "disk" else f"pattern {pattern!r}"
        raise TemplateError(f"{where} {', '.join(bad)}: not a key of {what}")
    values = canonical_values(pattern, {k: v for k, v in sets.items() if k in keys}, where)
    return values, {k: v for k, v in sets.items() if k in out_keys}
