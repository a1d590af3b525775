"""Parameter tables: one row per user-facing quantity, shared by API, templates and CLI.

Patterns (:mod:`maskgen.patterns.registry`) and disk targets
(:mod:`maskgen.disk.registry`) declare their parameters as :class:`Param` rows; the
CLI options, template keys, help texts and the first validation of every value are
generated from those rows.  ``Param.name`` is the one spelling of a quantity in the
Python API, in templates and in reports (``lambda_par``, ``size``, ``corner_deg``);
``flag`` is how the command line spells it (``--lambda``), ``aliases`` are older
template spellings still read (``lambda``) and ``keyword`` the builder's own keyword
where it differs (``lam_par``, the physics symbol).  Lengths are mm unless the name
says otherwise.

>>> size = Param("size", float, 20.0, unit="mm", low=0, low_open=True, high=10_000)
>>> size.check(12)
12.0
>>> size.check(-3)
Traceback (most recent call last):
...
maskgen.errors.PatternError: size=-3 must be a length in mm in (0, 10000]
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from maskgen.errors import MaskgenError, PatternError, TemplateError

#: kinds a parameter can have; ``object`` is passed through unchecked (a curve, a path).
KINDS = (float, int, str, bool, object)


@dataclass(frozen=True)
class Param:
    """One parameter: name, type, default, unit, allowed range, help.

    Parameters
    ----------
    name : str
        The key in the API, templates and reports.
    kind : type
        ``float``, ``int``, ``str`` (a free string or, with ``choices``, one of them),
        ``bool`` or ``object`` (anything; the builder checks it).
    default : object
        Value when not given; ``None`` means "not set" (the builder decides).
    unit : str
        ``"mm"``, ``"deg"`` or ``""`` (dimensionless), shown in help and messages.
    low, high : float, optional
        Range of a number; ``low_open``/``high_open`` exclude the end.
    choices : tuple
        Allowed values (of a ``str`` or ``int`` parameter).
    help : str
        One line for ``--help`` and the docs.
    flag : str, optional
        The command-line option; default ``--`` + name with dashes.
    aliases : tuple of str
        Other template keys read as this one (older spellings).
    keyword : str, optional
        The builder's keyword, where it differs from ``name``.
    metavar : str, optional
        Placeholder in ``--help`` (``"'x,y x,y ...'"``).
    builder_checks : bool
        The builder validates this value itself, with the message users should see
        (naming the same key); :meth:`check` then leaves it alone and the row's range
        documents what the builder enforces (a test holds them to it).
    """

    name: str
    kind: type = float
    default: Any = None
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple = ()
    help: str = ""
    flag: str | None = None
    aliases: tuple[str, ...] = ()
    keyword: str | None = None
    metavar: str | None = None
    builder_checks: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise TypeError(f"Param {self.name}: kind={self.kind!r} must be one of {KINDS}")

    @property
    def cli_flag(self) -> str:
        return self.flag or "--" + self.name.replace("_", "-")

    @property
    def builder_keyword(self) -> str:
        return self.keyword or self.name

    @property
    def allowed(self) -> str:
        """The allowed values in words: ``"a length in mm in (0, 10000]"``."""
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind is bool:
            return "true or false"
        if self.kind is str:
            return "a string"
        if self.kind is int:
            return f"an integer in [{self.low:g}, {self.high:g}]"
        if self.kind is not float:
            return "a value"
        if self.high is None:
            bound = f"{'>' if self.low_open else '>='} {self.low:g}" if self.low is not None else ""
            what = "a finite length in mm" if self.unit == "mm" else "a finite number"
            return f"{what} {bound}".rstrip()
        interval = (f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}"
                    f"{')' if self.high_open else ']'}")
        if self.unit == "mm":
            return f"a length in mm in {interval}"
        return f"a finite number in {interval}" + (f" {self.unit}" if self.unit else "")

    def accepts(self, value: Any) -> bool:
        """Whether ``value`` (not None) is of this kind and in range."""
        kind = self.kind
        if kind is object:
            return True
        if kind is bool:
            return isinstance(value, bool)
        if kind is str:
            return isinstance(value, str) and (not self.choices or value in self.choices)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return False
        if self.choices:
            return value in self.choices and (kind is not int or isinstance(value, numbers.Integral))
        if kind is int and not isinstance(value, numbers.Integral):
            return False
        if not math.isfinite(value):
            return False
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        if self.high is not None and (value >= self.high if self.high_open else value > self.high):
            return False
        return True

    def check(self, value: Any, *, label: str | None = None,
              error: type[MaskgenError] = PatternError) -> Any:
        """``value`` converted to the kind (ints stay ints); ``None`` passes (not set), and
        so does anything when the builder checks the value itself.

        Raises ``error`` naming ``label`` (default: the name) and the allowed values.
        """
        if value is None or self.builder_checks:
            return value
        if not self.accepts(value):
            raise named_error(error, "{}=" + _literal(f"{value!r} must be {self.allowed}"),
                              Name(label or self.name))
        if self.kind is float:
            return float(value)
        if self.kind is int:
            return int(value)
        return value

    def describe(self) -> dict:
        """Plain values for docs and ``--help``: name, flag, kind, default, unit, allowed, help."""
        return {"name": self.name, "flag": self.cli_flag, "kind": self.kind.__name__,
                "default": self.default, "unit": self.unit, "allowed": self.allowed,
                "help": self.help, "aliases": list(self.aliases)}


class Name(str):
    """A parameter name inside an error message: the CLI says its flag there instead."""


def _literal(text: str) -> str:
    return text.replace("{", "{{").replace("}", "}}")


def named_error(error: type[MaskgenError], text: str, *args: Any) -> MaskgenError:
    """``error(text.format(*args))`` that remembers which arguments are names (:class:`Name`).

    The message names parameters as the API and templates spell them; the CLI, which
    knows its flags, renders it again with :func:`render_names`.

    >>> exc = named_error(PatternError, "{}={!r} is too big", Name("size"), 30.0)
    >>> str(exc), render_names(exc, {"size": "--size"})
    ('size=30.0 is too big', '--size=30.0 is too big')
    """
    exc = error(text.format(*args))
    exc.named_message = (text, args)
    return exc


def render_names(exc: BaseException, spell: Mapping[str, str]) -> str:
    """The message of ``exc`` with each :class:`Name` in ``spell`` replaced by its spelling."""
    text, args = getattr(exc, "named_message", (None, ()))
    if text is None:
        return str(exc)
    return text.format(*(spell.get(a, a) if isinstance(a, Name) else a for a in args))


def table(params: Iterable[Param]) -> dict[str, Param]:
    """``{name: Param}`` in order; refuses a name or alias used twice."""
    out: dict[str, Param] = {}
    seen: set[str] = set()
    for p in params:
        for key in (p.name, *p.aliases):
            if key in seen:
                raise ValueError(f"parameter {key!r} declared twice")
            seen.add(key)
        out[p.name] = p
    return out


def canonical(params: Mapping[str, Param], given: Mapping[str, Any], *, owner: str,
              aliases: bool = True) -> dict[str, Any]:
    """``given`` with aliases renamed to names and ``None`` values dropped.

    A quantity given under two spellings takes the later one (an override after a
    template's value).  Raises :class:`~maskgen.errors.TemplateError` for a key that is
    neither a name nor (with ``aliases``) an alias.
    """
    rename = {a: p.name for p in params.values() for a in (p.aliases if aliases else ())}
    out: dict[str, Any] = {}
    unknown = []
    for key, value in given.items():
        name = rename.get(key, key)
        if name not in params:
            unknown.append(key)
        elif value is not None:
            out[name] = value
    if unknown:
        raise TemplateError(f"unknown key(s) {', '.join(sorted(unknown))} for {owner}; "
                            f"allowed: {', '.join(params)}")
    return out


def spellings(params: Mapping[str, Param]) -> tuple[str, ...]:
    """Every key a template may use for ``params``: names, then aliases."""
    return (*params, *(a for p in params.values() for a in p.aliases))
