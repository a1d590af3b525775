"""The pattern registry: name -> builder, parameter table, isometry seed.

Each pattern module registers itself at its end (``register(Pattern(...))``); the
pattern commands, ``maskgen build``, template keys, ``maskgen relax``'s scenes, the
help texts and the all-patterns test are generated from here, so adding a pattern is
one module plus the import that registers it (``maskgen/patterns/__init__.py``).

>>> from maskgen.patterns.registry import build_layout, get_pattern, pattern_names
>>> pattern_names()
('cone', 'anticone', 'array', 'bistrip', 'snap', 'spiral')
>>> get_pattern("array").param("nx").allowed
'an integer in [1, 200]'
>>> build_layout("cone", {"lambda_par": 0.8, "size": 20}).name
'cone'
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from maskgen.errors import TemplateError
from maskgen.layout import Layout
from maskgen.material import NU_RANGE, STRETCH_RANGE
from maskgen.params import Param, canonical, table

#: ``prepare(values, given) -> builder keywords``: ``values`` are every parameter with
#: defaults filled in, ``given`` the names the caller set.
Prepare = Callable[[dict, frozenset], dict]
#: ``isometry(layout, xy (N, 2) mm) -> (N, 3) mm``: an exact isometry of the target metric.
Isometry = Callable[[Layout, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Pattern:
    """A registered pattern.

    Parameters
    ----------
    name : str
        Command and template name (``maskgen cone``, ``pattern = "cone"``).
    builder : callable
        Pure function returning a :class:`~maskgen.layout.Layout`.
    params : tuple of Param
        Every parameter, in ``--help`` order.
    summary : str
        What the pattern is, for ``--help`` and the docs.
    example : str
        A command line that builds it.
    prepare : callable, optional
        Turns parameter values into builder keywords when that is more than renaming
        (reading a curve file, a size that sets both sides); default: each value under
        its ``Param.builder_keyword``.
    isometry : callable, optional
        Exact isometry of the pattern's target metric, the relaxer's seed (``None``:
        the flat sheet).
    seed_name : str
        What ``isometry`` makes (``"pyramid"``), for reports.
    smooth_start : bool
        Start the relaxation from the isometry's height refitted smooth about the
        centre (single-tip patterns; see :func:`maskgen.scenes.layout_scene`).
    scene_length : callable, optional
        ``layout -> L`` (mm), the length thickness and mesh size are measured against;
        default half the sheet's smaller side.
    apex : bool
        The layout has one cone tip at the sheet centre whose height the relaxed shape
        is measured against (``pyramid_height_mm``).
    sample : mapping
        Values of a small instance, quick to build, render and relax: the all-patterns
        test (``tests/test_registries.py``) runs every pattern with them.
    """

    name: str
    builder: Callable[..., Layout]
    params: tuple[Param, ...]
    summary: str
    example: str
    prepare: Prepare | None = None
    isometry: Isometry | None = None
    seed_name: str = "flat"
    smooth_start: bool = False
    scene_length: Callable[[Layout], float] | None = None
    apex: bool = False
    sample: Mapping[str, Any] = field(default_factory=dict)
    _table: dict = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_table", table(self.params))

    @property
    def keys(self) -> tuple[str, ...]:
        """Parameter names: the pattern's template keys and API keywords."""
        return tuple(self._table)

    def param(self, name: str) -> Param:
        return self._table[name]

    def defaults(self) -> dict:
        return {p.name: p.default for p in self.params}

    def resolve(self, given: Mapping[str, Any], *, aliases: bool = True) -> tuple[dict, frozenset]:
        """``(values, given names)``: defaults overlaid with the checked values given.

        ``None`` means not given; unknown keys raise TemplateError, values outside
        their range PatternError naming the key.
        """
        values = canonical(self._table, given, owner=f"pattern {self.name!r}", aliases=aliases)
        checked = {k: self._table[k].check(v) for k, v in values.items()}
        return {**self.defaults(), **checked}, frozenset(checked)

    def build(self, given: Mapping[str, Any] | None = None, **values: Any) -> Layout:
        """The layout for these values (API names; templates may use aliases)."""
        resolved, names = self.resolve({**(given or {}), **values})
        if self.prepare is not None:
            kwargs = self.prepare(resolved, names)
        else:
            kwargs = {self._table[k].builder_keyword: v for k, v in resolved.items()}
        return self.builder(**kwargs)

    def length(self, layout: Layout) -> float:
        """The scene length L (mm) of one of this pattern's layouts."""
        if self.scene_length is not None:
            return float(self.scene_length(layout))
        x0, y0, x1, y1 = layout.sheet.bounds
        return 0.5 * min(x1 - x0, y1 - y0)


_PATTERNS: dict[str, Pattern] = {}


def register(pattern: Pattern) -> Pattern:
    """Add ``pattern`` to the registry (its name must be new); returns it."""
    if pattern.name in _PATTERNS or pattern.name == "disk":
        raise ValueError(f"pattern {pattern.name!r} is registered already")
    _PATTERNS[pattern.name] = pattern
    return pattern


def pattern_names() -> tuple[str, ...]:
    """Registered pattern names, in registration order."""
    return tuple(_PATTERNS)


def patterns() -> tuple[Pattern, ...]:
    return tuple(_PATTERNS.values())


def get_pattern(name: str) -> Pattern:
    """The registered pattern ``name``; TemplateError listing the names otherwise."""
    try:
        return _PATTERNS[name]
    except (KeyError, TypeError):
        raise TemplateError(f"pattern={name!r} must be one of {', '.join(_PATTERNS)}") from None


def find_pattern(name: str) -> Pattern | None:
    """The registered pattern ``name``, or None (a layout read from a file, say)."""
    return _PATTERNS.get(name)


def build_layout(pattern: str, given: Mapping[str, Any]) -> Layout:
    """The layout for ``pattern`` from plain values (``None`` = not given)."""
    return get_pattern(pattern).build(given)


def material_params(lambda_default: float = 0.9, nu_default: float = 0.5) -> tuple[Param, Param]:
    """The two material rows every pattern shares: ``lambda_par`` and ``nu``."""
    return (
        Param("lambda_par", float, lambda_default, low=STRETCH_RANGE[0], high=STRETCH_RANGE[1],
              flag="--lambda", aliases=("lambda",), keyword="lam_par", builder_checks=True,
              help="Stretch along the director when lit, lambda_par (dimensionless, > 0; "
                   "< 1 contracts)."),
        Param("nu", float, nu_default, low=NU_RANGE[0], high=NU_RANGE[1], builder_checks=True,
              help="Perpendicular stretch exponent: lambda_perp = lambda_par^-nu "
                   "(0.5 LCE, ~2 photo-glass, 0 barromorph)."),
    )


def sheet_params(size: float | None = 20.0, width: float | None = None,
                 height: float | None = None) -> tuple[Param, Param, Param]:
    """``size``/``width``/``height`` of a rectangular sheet, mm."""
    def length(name, default, text):
        return Param(name, float, default, unit="mm", low=0, low_open=True, high=10_000.0,
                     help=text)
    return (length("size", size, "Side of a square sheet, mm."),
            length("width", width, "Sheet extent along x (the director), mm."),
            length("height", height, "Sheet extent along y, mm."))

