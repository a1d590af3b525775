"""The disk-target registry: name -> target factory and the parameters it uses.

A disk design is a flat namespace of parameters (:data:`DISK_PARAMS`: the sheet, the
material, the calibration, and the union of every target's own); each target names
the ones it uses and the ones it needs.  ``maskgen disk TARGET``, disk templates
(``pattern = "disk"``), ``maskgen relax disk ...`` and the help texts are generated
from here.  Targets register where they are defined (:mod:`maskgen.disk.targets`,
:mod:`maskgen.disk.profile`).

>>> from maskgen.disk.registry import make_target, target_names
>>> target_names()
('cone', 'sphere', 'cylinder', 'truncated-cone', 'negative-k', 'profile')
>>> make_target({"target": "sphere", "curvature_radius": 7.0}).curvature_radius
7.0
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from maskgen.errors import DesignError, FileFormatError, TemplateError
from maskgen.material import NU_RANGE
from maskgen.params import Name, Param, canonical, named_error, table


def _length(name: str, help: str, default: float | None = None) -> Param:
    return Param(name, float, default, unit="mm", low=0, low_open=True, help=help,
                 builder_checks=True)


#: Every parameter of a disk design; ``target`` picks which of the target rows apply.
DISK_PARAMS: dict[str, Param] = table((
    Param("target", str, None, help="The surface of revolution to make (a registered target)."),
    _length("radius", "Sheet (outer) radius, mm.", 10.0),
    Param("hole", float, None, unit="mm", low=0, builder_checks=True,
          help="Inner radius of an annulus, mm (the fixed inner rim)."),
    Param("nu", float, 0.5, low=NU_RANGE[0], high=NU_RANGE[1], builder_checks=True, help="lambda_perp = lambda_par^-nu."),
    Param("lambda_par", float, None, low=0, low_open=True, high=1, flag="--lambda",
          aliases=("lambda",), builder_checks=True, help="Uniform lambda_par (cone)."),
    Param("sin_alpha", float, None, low=0, low_open=True, high=1, builder_checks=True,
          help="Sine of the cone semi-angle, (0, 1]."),
    _length("curvature_radius", "Sphere radius / negative-K length A, mm."),
    Param("profile", str, None, metavar="CSV", help="Profile CSV: rho,psi or r,z in mm."),
    Param("columns", str, None, choices=("rho,psi", "r,z"), builder_checks=True,
          help="Meaning of a headerless profile CSV's two columns."),
    Param("inner_lambda", float, None, low=0, low_open=True, high=1, builder_checks=True,
          help="Annulus: lambda_par at the inner rim instead of a fixed rim (sets c of eq. 6)."),
    Param("calibration", str, None,
          help="Calibration JSON from 'maskgen calibrate', or 'demo'."),
    Param("clip", bool, False, flag="--clip/--no-clip",
          help="Clip lambda_par to what can be delivered (warns)."),
))


@dataclass(frozen=True)
class DiskTarget:
    """A registered target.

    Parameters
    ----------
    name : str
        ``maskgen disk NAME``, ``target = "NAME"``.
    make : callable
        ``values -> Target``, values being :data:`DISK_PARAMS` with defaults filled in.
    uses : tuple of str
        Target rows of :data:`DISK_PARAMS` it reads (for help and refusing the rest).
    needs : tuple of str
        Rows it cannot do without; a missing one is refused naming it and its range.
    annulus : bool
        Made on an annulus: needs ``hole``.
    summary : str
        One line for help and docs.
    sample : mapping
        Values of a small instance (the registry test designs every target with them).
    """

    name: str
    make: Callable[[dict], Any]
    uses: tuple[str, ...] = ()
    needs: tuple[str, ...] = ()
    annulus: bool = False
    summary: str = ""
    sample: Mapping[str, Any] = field(default_factory=dict)

    def build(self, values: Mapping[str, Any]):
        """The target from plain values (defaults filled in by :func:`resolve`)."""
        if self.annulus and not values.get("hole"):
            raise named_error(DesignError, "target {!r} is an annulus: give {} (inner radius, "
                              "mm, > 0)", self.name, Name("hole"))
        for key in self.needs:
            if values.get(key) is None:
                p = DISK_PARAMS[key]
                raise named_error(DesignError, "disk {} needs {} ({})", self.name, Name(key),
                                  _needs_text(p))
        return self.make(values)


def _needs_text(p: Param) -> str:
    if p.unit == "mm":
        return "mm, > 0"
    return "in " + p.allowed.split(" in ", 1)[-1]


_TARGETS: dict[str, DiskTarget] = {}


def register_target(target: DiskTarget) -> DiskTarget:
    if target.name in _TARGETS:
        raise ValueError(f"disk target {target.name!r} is registered already")
    unknown = set(target.uses) - set(DISK_PARAMS)
    if unknown:
        raise ValueError(f"disk target {target.name!r} uses undeclared rows {sorted(unknown)}")
    _TARGETS[target.name] = target
    return target


def target_names() -> tuple[str, ...]:
    return tuple(_TARGETS)


def get_target(name: str) -> DiskTarget:
    try:
        return _TARGETS[name]
    except (KeyError, TypeError):
        raise TemplateError(f"target={name!r} must be one of {', '.join(_TARGETS)}") from None


def defaults() -> dict:
    return {p.name: p.default for p in DISK_PARAMS.values()}


def resolve(given: Mapping[str, Any], *, aliases: bool = True) -> dict:
    """Defaults overlaid with the checked values given (``None`` = not given)."""
    values = canonical(DISK_PARAMS, given, owner="a disk", aliases=aliases)
    checked = {k: DISK_PARAMS[k].check(v, error=DesignError) for k, v in values.items()}
    return {**defaults(), **checked}


def make_target(given: Mapping[str, Any]):
    """The target surface named by ``given["target"]``, from plain values."""
    values = resolve(given)
    return get_target(values["target"]).build(values)


def profile_target(values: Mapping[str, Any]):
    """A :class:`~maskgen.disk.profile.Profile` from ``profile`` (a CSV path) and ``columns``."""
    from maskgen.disk.profile import Profile

    if values["profile"] is None:
        raise DesignError("disk profile needs a CSV (rho,psi or r,z in mm)")
    if not Path(values["profile"]).exists():
        raise FileFormatError(f"profile={values['profile']!r}: no such file")
    return Profile.from_csv(values["profile"], columns=values["columns"])


__all__ = ["DISK_PARAMS", "DiskTarget", "defaults", "get_target",
           "make_target", "profile_target", "register_target", "resolve", "target_names"]
