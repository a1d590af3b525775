"""Target + calibration -> a checked disk design, its grey-scale map and its report.

:func:`design_disk` is the whole of ``maskgen disk``: the inverse design (eqs 6-7)
of a registered target (:mod:`maskgen.disk.registry`), checked against the range of
``lambda_par`` the calibration delivers, rendered to grey levels through the
calibration, with the report a lab keeps beside the PNG.  Nothing here writes files.

>>> d = design_disk({"target": "sphere", "radius": 10, "curvature_radius": 7,
...                  "calibration": "demo", "dpi": 100})
>>> round(d.design.rim_radius, 3), d.grey_map.pixels.shape
(6.987, (87, 87))
>>> sorted(d.report(command="doctest"))[:4]
['calibration', 'calibration_used', 'command', 'design']
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Mapping

import numpy as np

from maskgen.calibration.sources import LoadedCalibration, load_calibration
from maskgen.disk import registry
from maskgen.disk.inverse import Design, design
from maskgen.errors import DesignError, RenderError, TemplateError
from maskgen.params import Param, canonical, table
from maskgen.render.grey import LAMBDA_SLACK, MAX_SAMPLES, Dither, GreyOptions

#: Raster options of a grey-scale map; ``margin`` and ``samples`` are the template and
#: CLI names of GreyOptions' ``margin_mm`` and ``radial_samples``.
DISK_OUTPUT_PARAMS: dict[str, Param] = table((
    Param("dpi", float, 1200.0, low=10, high=100_000, help="Resolution, dots per inch."),
    Param("bits", int, 8, choices=(8, 16), help="Grey depth."),
    Param("dither", str, "none", choices=tuple(d.value for d in Dither),
          help="Binary output dithered instead of grey levels."),
    Param("margin", float, 1.0, unit="mm", low=0, high=1000, keyword="margin_mm",
          help="Unlit border, mm."),
    Param("mirror", bool, False, flag="--mirror/--no-mirror", help="Mirror left-right."),
    Param("samples", int, 4097, low=17, high=MAX_SAMPLES, keyword="radial_samples",
          help="Radial grid points the chain is evaluated on (accuracy knob)."),
))
#: Every key of a disk design, with its default (templates: pattern = "disk").
DISK_KEYS = registry.defaults()


def grey_options(values: Mapping[str, Any]) -> GreyOptions:
    """GreyOptions from output values (``None`` = default)."""
    given = canonical(DISK_OUTPUT_PARAMS, values, owner="a disk's output")
    v = {p.name: p.default for p in DISK_OUTPUT_PARAMS.values()} | {
        k: DISK_OUTPUT_PARAMS[k].check(x, error=RenderError) for k, x in given.items()}
    return GreyOptions(dpi=float(v["dpi"]), bits=int(v["bits"]), dither=Dither(v["dither"]),
                       margin_mm=float(v["margin"]), mirror=bool(v["mirror"]),
                       radial_samples=int(v["samples"]))


def check_delivery(d: Design, lambda_range: tuple[float, float], clip: bool) -> list[str]:
    """Warnings for a design the calibration delivers; DesignError if it cannot.

    ``lambda_par`` above the calibrated maximum by less than ``LAMBDA_SLACK`` (the light
    source's black level) is delivered as the maximum, with a warning; more is refused
    unless ``clip``.
    """
    lam_lo, lam_hi = lambda_range
    warnings = list(d.warnings)
    if lam_hi + 1e-12 < d.lambda_required_max <= lam_hi + LAMBDA_SLACK:
        warnings.append(f"lambda_par up to {d.lambda_required_max:.6g} is delivered as {lam_hi:.6g} "
                        f"(the light source's black level); difference below {LAMBDA_SLACK:g}")
    elif d.lambda_required_max > lam_hi + 1e-12:
        above = d.R_mm[d.lambda_par > lam_hi + 1e-12]
        msg = (f"the design needs lambda_par up to {d.lambda_required_max:.6g} at R in "
               f"[{above.min():.4g}, {above.max():.4g}] mm but the calibration delivers at most "
               f"{lam_hi:.6g}")
        if not clip:
            raise DesignError(msg + " (pass clip=True to clip)")
        warnings.append("clipped: " + msg)
    return warnings


def make_design(values: Mapping[str, Any], calibration=None):
    """``(design, warnings, (lam_lo, lam_hi))`` for plain disk values.

    With a calibration the design is made for its ``lambda_par`` range and checked
    against it (:func:`check_delivery`); without, it is the plain inverse design and the
    range is ``(lam_min, 1)``.
    """
    v = registry.resolve(values)
    target = registry.get_target(v["target"]).build(v)
    if calibration is None:
        d = design(target, v["radius"], nu=v["nu"], hole=v["hole"] or None,
                   inner_lambda=v["inner_lambda"], clip=bool(v["clip"]))
        return d, list(d.warnings), (d.lam_min, 1.0)
    lam_lo, lam_hi = calibration.lambda_range
    d = design(target, v["radius"], nu=v["nu"], hole=v["hole"] or None,
               inner_lambda=v["inner_lambda"], lam_min=lam_lo, clip=bool(v["clip"]))
    # what the calibration itself must say (a non-monotone curve accepted with
    # --allow-non-monotone) goes with every design made from it
    warnings = check_delivery(d, (lam_lo, lam_hi), bool(v["clip"])) + list(calibration.warnings)
    return d, warnings, (lam_lo, lam_hi)


@dataclass(frozen=True, eq=False)
class DiskDesign:
    """A checked disk design and what it takes to make it.

    ``values`` are the design's parameters (defaults filled in); ``design`` the inverse
    design (:class:`~maskgen.disk.inverse.Design`); ``warnings`` everything the design
    and the calibration check said; ``calibration`` (with ``calibration_source`` and
    ``calibration_sha256``) the curves it was checked against, or None; ``lambda_range``
    what they deliver; ``options`` the raster options of :attr:`grey_map`.
    """

    values: Mapping[str, Any]
    design: Design
    warnings: tuple[str, ...]
    lambda_range: tuple[float, float]
    options: GreyOptions
    calibration: Any = None
    calibration_source: str | None = None
    calibration_sha256: str | None = None

    @property
    def target(self) -> str:
        return self.values["target"]

    def lambda_delivered(self, R_mm) -> np.ndarray:
        """``lambda_par(R)`` as delivered: the design clipped to the calibrated range."""
        lam_lo, lam_hi = self.lambda_range
        return np.clip(self.design.lambda_at(R_mm), lam_lo, lam_hi)

    def _calibrated(self):
        if self.calibration is None:
            load_calibration(None)  # raises, saying how to give one
        return self.calibration

    @cached_property
    def grey_map(self):
        """The rendered :class:`~maskgen.render.grey.GreyMap` (pixels and what they deliver)."""
        from maskgen.render.grey import render_disk

        d = self.design
        return render_disk(self.lambda_delivered, d.radius, d.hole, self._calibrated(), self.options)

    @cached_property
    def shape(self):
        """The shape the design makes (:meth:`Design.predicted_shape`)."""
        return self.design.predicted_shape()

    def provenance(self, command: str = "python") -> dict:
        from maskgen import __version__

        return {"maskgen_version": __version__, "command": command, "target": self.design.describe(),
                "calibration": {"source": self.calibration_source, "sha256": self.calibration_sha256},
                "warnings": list(self.warnings)}

    def png_bytes(self, command: str = "python") -> bytes:
        """The grey-scale map as PNG, provenance in its metadata."""
        from maskgen.render.grey import grey_png_bytes

        return grey_png_bytes(self.grey_map, self.options, self.provenance(command))

    def html_bytes(self, command: str = "python") -> bytes:
        """The design report page (map at true size, lambda/intensity/grey(R), shape)."""
        from maskgen.report.design import disk_html  # imported on use

        return disk_html(self.design, self.grey_map, self._calibrated(), self.options,
                         self.provenance(command), list(self.warnings))

    def report(self, *, command: str = "python", outputs: list[str] | tuple = ()) -> dict:
        """The sidecar report: lambda_par(R), intensity(R), grey(R), calibration, shape."""
        from maskgen.calibration import to_json_dict

        d, grey_map, options, shape = self.design, self.grey_map, self.options, self.shape
        calibration = self._calibrated()
        R = np.linspace(d.hole, d.radius, 501)
        lam = self.lambda_delivered(R)
        levels = calibration.lambda_to_grey(lam, bits=options.bits)
        return {
            **self.provenance(command),
            "design": d.describe(),
            "profile": {"R_mm": R.tolist(), "lambda_par": lam.tolist(),
                        "intensity_mw_cm2": np.asarray(calibration.lambda_to_intensity(lam)).tolist(),
                        "grey": np.asarray(levels.grey).tolist(),
                        "lambda_delivered": np.asarray(levels.lambda_delivered).tolist()},
            "grey_bits": options.bits,
            "quantisation_error_lambda": grey_map.quantisation_error,
            "interpolation_error_lambda": grey_map.interpolation_error,
            "dither": options.dither.value,
            "lit_fraction_error": grey_map.lit_fraction_error,
            "raster": {"dpi": options.dpi, "pixel_mm": options.pixel_mm, "mirror": options.mirror,
                       "width_px": int(grey_map.pixels.shape[1]),
                       "height_px": int(grey_map.pixels.shape[0])},
            "predicted_shape": {**shape.describe(), "R_mm": shape.R_mm.tolist(),
                                "rho_mm": shape.rho_mm.tolist(), "psi_mm": shape.psi_mm.tolist(),
                                "z_mm": [None if not np.isfinite(z) else z for z in shape.z_mm.tolist()]},
            "target_profile": {"rho_mm": d.rho_mm.tolist(), "psi_mm": d.psi_mm.tolist(),
                               "z_mm": d.z_mm.tolist()},
            "calibration_used": {"source": self.calibration_source, "sha256": self.calibration_sha256,
                                 "lambda_range": list(self.lambda_range),
                                 "content": to_json_dict(calibration)},
            "outputs": [str(p) for p in outputs],
        }

    def report_bytes(self, *, command: str = "python", outputs: list[str] | tuple = ()) -> bytes:
        """:meth:`report` as JSON (indent 1; NaN and inf as null)."""
        body = self.report(command=command, outputs=outputs)
        return json.dumps(body, indent=1, default=_jsonable).encode()

    def plot_png(self) -> bytes:
        """lambda_par(R), the map and the predicted profile, as one PNG figure."""
        from maskgen.render.disk_plot import disk_plot_png

        return disk_plot_png(self.design, self.shape, self.grey_map, self._calibrated())


def design_disk(values: Mapping[str, Any] | None = None, /, **kwargs: Any) -> DiskDesign:
    """A checked disk design from plain values (:data:`DISK_KEYS` and
    :data:`DISK_OUTPUT_PARAMS` names; ``None`` = default).

    ``calibration`` is a JSON path, ``"demo"``, a loaded calibration, or None (the plain
    inverse design: no grey map).  Raises DesignError for a design the calibration
    cannot deliver (``clip=True`` clips it, with a warning).
    """
    given = {**(values or {}), **kwargs}
    out_keys = set(DISK_OUTPUT_PARAMS)
    options = grey_options({k: v for k, v in given.items() if k in out_keys})
    v = registry.resolve({k: x for k, x in given.items() if k not in out_keys})
    if v["target"] is None:
        raise TemplateError(f"a disk needs target = one of {', '.join(registry.target_names())}")
    source = v["calibration"]
    loaded = None
    if source is not None:
        loaded = (source if isinstance(source, LoadedCalibration) else
                  LoadedCalibration(source, "python", None) if not isinstance(source, (str, bytes))
                  and hasattr(source, "lambda_range") else load_calibration(source))
        v = {**v, "calibration": loaded.source}
    d, warnings, lam_range = make_design(v, None if loaded is None else loaded.calibration)
    return DiskDesign(v, d, tuple(warnings), lam_range, options,
                      *(loaded if loaded is not None else (None, None, None)))


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return str(value)
