"""One calibration JSON file: material curve and/or projector response.

Layout (``schema_version`` 1)::

    {"schema": "maskgen-calibration", "schema_version": 1, "maskgen_version": "...",
     "material":  {"model", "units", "domain_mw_cm2", "lambda_range", "metadata",
                   "settings", "data", "bins", "pchip", "hill"} or null,
     "projector": {"model", "measured_in", "units", "bits", "grey_range", "intensity_range_mw_cm2",
                   "metadata", "settings", "data", "bins", "table", "gamma"} or null}

Everything a curve needs is stored (raw points, binned means, PCHIP knots, fitted
parameters with uncertainties and covariance, fit quality), so reading rebuilds the
calibration without re-fitting and ``to_json_dict(from_json_dict(d)) == d``.  Floats are
written with ``repr`` precision; non-finite values are written as ``null``.
"""
from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path

import numpy as np

from maskgen.calibration._fitting import Bins, FitQuality
from maskgen.calibration._fitting import pchip as pchip_curve
from maskgen.calibration.chain import Calibration
from maskgen.calibration.csvdata import MaterialData, ProjectorData
from maskgen.calibration.hill import HILL_FORMULA, HILL_PARAMETERS, HillFit, hill_lambda
from maskgen.calibration.material import MaterialCalibration, PchipCurve
from maskgen.calibration.metadata import CalibrationMetadata
from maskgen.calibration.gamma import GAMMA_FORMULA, GAMMA_PARAMETERS, GammaFit
from maskgen.calibration.projector import ProjectorCalibration, ProjectorTable
from maskgen.errors import CalibrationError, FileFormatError, MaskgenError, OutputExistsError
from maskgen.fileio import atomic_write

SCHEMA = "maskgen-calibration"
SCHEMA_VERSION = 1
MATERIAL_UNITS = {"intensity": "mW/cm2", "lambda_par": "1", "exposure": "s",
                  "wavelength": "nm", "temperature": "degC"}
PROJECTOR_UNITS = {"grey": "level at 'bits'", "intensity": "mW/cm2", "wavelength": "nm"}


def _maskgen_version() -> str | None:
    try:
        from maskgen import __version__
    except ImportError:  # pragma: no cover - the package is importable wherever this runs
        return None
    return __version__


# -- encoding ---------------------------------------------------------------------------
def _num(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _list(arr) -> list:
    arr = np.asarray(arr)
    if arr.dtype.kind in "iu":
        return arr.tolist()
    if arr.dtype.kind == "f" and np.all(np.isfinite(arr)):
        return arr.tolist()  # the same floats, without a Python call per value
    return [_list(row) for row in arr] if arr.ndim > 1 else [_num(v) for v in arr]


def _array(values, missing: float = math.nan) -> np.ndarray:
    try:
        arr = np.array(values, dtype=float)  # None reads as nan; JSON here holds no NaN
    except (TypeError, ValueError):
        arr = None
    if arr is not None:
        if not math.isnan(missing):
            arr[np.isnan(arr)] = missing
        return arr

    def conv(v):
        return [conv(x) for x in v] if isinstance(v, list) else (missing if v is None else float(v))
    return np.array(conv(values), dtype=float)


def _value(v, missing: float = math.nan) -> float:
    return missing if v is None else float(v)


#: Residuals of fits to more points than this are not stored (``null``): they follow from
#: the stored data and curve, and a million of them took a second to write and to read.
STORED_RESIDUALS_MAX = 100_000


def _quality(q: FitQuality) -> dict:
    residuals = _list(q.residuals) if q.residuals.size <= STORED_RESIDUALS_MAX else None
    return {"residuals": residuals, "rms": _num(q.rms), "r_squared": _num(q.r_squared),
            "dof": q.dof}


def _read_quality(d: dict, recompute=None) -> FitQuality:
    """``recompute()`` gives the residuals a file did not store (``null``)."""
    if d["residuals"] is None and recompute is not None:
        residuals = recompute()
    else:
        residuals = _array(d["residuals"])
    return FitQuality(residuals, _value(d["rms"]), _value(d["r_squared"]), int(d["dof"]))


def _bins(b: Bins, x: str, y: str) -> dict:
    return {x: _list(b.x), f"{y}_mean": _list(b.mean), f"{y}_std": _list(b.std),
            f"{y}_sem": _list(b.sem), "count": _list(b.count), "noise_std": _num(b.noise_std),
            "noise_source": b.noise_source}


def _read_bins(d: dict, x: str, y: str) -> Bins:
    return Bins(_array(d[x]), _array(d[f"{y}_mean"]), _array(d[f"{y}_std"]),
                _array(d[f"{y}_sem"]), np.array(d["count"], dtype=np.int64),
                _value(d["noise_std"]), str(d["noise_source"]))


def _result(r, names: tuple[str, ...], formula: str) -> dict:
    return {"formula": formula, **{n: _num(getattr(r, n)) for n in names},
            "stderr": {n: _num(s) for n, s in zip(names, r.stderr)},
            "covariance": _list(r.covariance), "success": bool(r.success), "status": int(r.status),
            "message": r.message, "nfev": int(r.nfev), "quality": _quality(r.quality)}


def _read_result(d: dict, names: tuple[str, ...], residuals=None) -> dict:
    """Fields of a fit result; ``residuals(params)`` recomputes unstored residuals."""
    params = [_value(d[n]) for n in names]
    return {**dict(zip(names, params)),
            "stderr": np.array([_value(d["stderr"][n], math.inf) for n in names]),
            "covariance": _array(d["covariance"], math.inf), "success": bool(d["success"]),
            "status": int(d["status"]), "message": str(d["message"]), "nfev": int(d["nfev"]),
            "quality": _read_quality(d["quality"], None if residuals is None
                                     else (lambda: residuals(params)))}


def material_to_dict(m: MaterialCalibration) -> dict:
    """JSON-ready dict of a material calibration."""
    data = m.data
    return {
        "model": m.model.value, "units": MATERIAL_UNITS,
        "domain_mw_cm2": list(m.domain_mw_cm2), "lambda_range": list(m.lambda_range),
        "metadata": m.metadata.as_dict(),
        "settings": {"intensity_tol_mw_cm2": m.intensity_tol_mw_cm2,
                     "monotone_sigma": m.monotone_sigma},
        "data": {"source": data.source, "intensity_mw_cm2": _list(data.intensity_mw_cm2),
                 "lambda_par": _list(data.lambda_par), "exposure_s": data.exposure_s,
                 "sample": None if data.sample is None else list(data.sample)},
        "bins": _bins(m.bins, "intensity_mw_cm2", "lambda"),
        "pchip": {"knots_mw_cm2": _list(m.pchip.knots_mw_cm2),
                  "knots_lambda_par": _list(m.pchip.knots_lambda_par),
                  "quality": _quality(m.pchip.quality)},
        "hill": _result(m.hill, HILL_PARAMETERS, HILL_FORMULA),
        "warnings": list(m.warnings),
    }


def material_from_dict(d: dict) -> MaterialCalibration:
    """Rebuild a material calibration from :func:`material_to_dict` output (no re-fit)."""
    raw = d["data"]
    data = MaterialData(_array(raw["intensity_mw_cm2"]), _array(raw["lambda_par"]),
                        raw["exposure_s"], None if raw["sample"] is None else tuple(raw["sample"]),
                        str(raw["source"]))
    knots_x, knots_y = _array(d["pchip"]["knots_mw_cm2"]), _array(d["pchip"]["knots_lambda_par"])

    def pchip_residuals():
        at = pchip_curve(knots_x, knots_y)(np.clip(data.intensity_mw_cm2, knots_x[0], knots_x[-1]))
        return data.lambda_par - at

    def hill_residuals(params):
        return data.lambda_par - hill_lambda(data.intensity_mw_cm2, *params)

    pchip = PchipCurve(knots_x, knots_y, _read_quality(d["pchip"]["quality"], pchip_residuals))
    return MaterialCalibration(
        data, _read_bins(d["bins"], "intensity_mw_cm2", "lambda"), pchip,
        HillFit(**_read_result(d["hill"], HILL_PARAMETERS, hill_residuals)), d["model"],
        CalibrationMetadata(**d["metadata"]), float(d["settings"]["intensity_tol_mw_cm2"]),
        float(d["settings"]["monotone_sigma"]), _warnings(d))


def projector_to_dict(p: ProjectorCalibration) -> dict:
    """JSON-ready dict of a projector calibration."""
    return {
        "model": p.model.value, "measured_in": p.measured_in.value, "units": PROJECTOR_UNITS,
        "bits": p.bits,
        "grey_range": list(p.grey_range(p.bits)),
        "intensity_range_mw_cm2": list(p.intensity_range_mw_cm2),
        "metadata": p.metadata.as_dict(), "settings": {"monotone_sigma": p.monotone_sigma},
        "data": {"source": p.data.source, "grey": _list(p.data.grey),
                 "intensity_mw_cm2": _list(p.data.intensity_mw_cm2)},
        "bins": _bins(p.bins, "grey", "intensity"),
        "table": {"knots_grey": _list(p.table.knots_grey),
                  "knots_intensity_mw_cm2": _list(p.table.knots_intensity_mw_cm2),
                  "quality": _quality(p.table.quality)},
        "gamma": {**_result(p.gamma, GAMMA_PARAMETERS, GAMMA_FORMULA), "g_max": p.gamma.g_max},
        "warnings": list(p.warnings),
    }


def projector_from_dict(d: dict) -> ProjectorCalibration:
    """Rebuild a projector calibration from :func:`projector_to_dict` output (no re-fit)."""
    raw = d["data"]
    data = ProjectorData(_array(raw["grey"]), _array(raw["intensity_mw_cm2"]), str(raw["source"]))
    t = d["table"]
    table = ProjectorTable(_array(t["knots_grey"]), _array(t["knots_intensity_mw_cm2"]),
                           _read_quality(t["quality"]))
    gamma = GammaFit(**_read_result(d["gamma"], GAMMA_PARAMETERS), g_max=float(d["gamma"]["g_max"]))
    return ProjectorCalibration(data, _read_bins(d["bins"], "grey", "intensity"), table, gamma,
                                d["model"], int(d["bits"]), CalibrationMetadata(**d["metadata"]),
                                float(d["settings"]["monotone_sigma"]),
                                # files written before 'measured_in' existed were video tables
                                d.get("measured_in", "video"), _warnings(d))


def _warnings(d: dict) -> tuple[str, ...]:
    """A part's stored warnings (files written before they were stored have none)."""
    raw = d.get("warnings", [])
    if not isinstance(raw, list) or not all(isinstance(w, str) for w in raw):
        raise FileFormatError(f"warnings={raw!r} must be a list of text")
    return tuple(raw)


def to_json_dict(calibration: Calibration) -> dict:
    """The whole calibration file as a JSON-ready dict."""
    m, p = calibration.material, calibration.projector
    return {"schema": SCHEMA, "schema_version": SCHEMA_VERSION,
            "maskgen_version": _maskgen_version(),
            "material": None if m is None else material_to_dict(m),
            "projector": None if p is None else projector_to_dict(p)}


def from_json_dict(d: dict, source: str = "<json>") -> Calibration:
    """Rebuild a :class:`Calibration` from :func:`to_json_dict` output.

    Raises
    ------
    FileFormatError
        If ``d`` is not a maskgen calibration of a schema version this code reads.
    CalibrationError
        If the stored curves are inconsistent (e.g. edited knots that are not monotone).
    """
    if not isinstance(d, dict) or d.get("schema") != SCHEMA:
        raise FileFormatError(
            f"{source}: not a maskgen calibration file (no \"schema\": \"{SCHEMA}\")")
    version = d.get("schema_version")
    if version != SCHEMA_VERSION:
        raise FileFormatError(
            f"{source}: schema_version={version!r}; this maskgen reads {SCHEMA_VERSION}")
    try:
        material = None if d.get("material") is None else material_from_dict(d["material"])
        projector = None if d.get("projector") is None else projector_from_dict(d["projector"])
    except MaskgenError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise FileFormatError(
            f"{source}: malformed calibration ({type(exc).__name__}: {exc})") from None
    return Calibration(material, projector)


def dumps(calibration: Calibration) -> bytes:
    """UTF-8 JSON bytes of a calibration (indented, strict: no NaN).

    Lists of numbers are written on one line each: indentation puts every number on a
    line of its own and runs json's pure-Python encoder, 30 s for a million points.
    """
    packed: list[str] = []

    def pack(value):
        if isinstance(value, dict):
            return {k: pack(v) for k, v in value.items()}
        # the lists _list writes are homogeneous: numbers (or null), or lists of them
        if isinstance(value, list) and value and not isinstance(value[0], (dict, str)):
            packed.append(json.dumps(value, allow_nan=False))
            return f"\u0000{len(packed) - 1}"
        return value

    text = json.dumps(pack(to_json_dict(calibration)), indent=2, allow_nan=False)
    text = re.sub(r'"\\u0000(\d+)"', lambda m: packed[int(m.group(1))], text)
    return (text + "\n").encode("utf-8")


def loads(text: str | bytes, source: str = "<json>") -> Calibration:
    """Parse calibration JSON text."""
    try:
        d = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(f"{source}: not valid JSON ({exc})") from None
    except RecursionError:
        raise FileFormatError(f"{source}: nested too deeply to be a calibration file") from None
    return from_json_dict(d, source)


def read_calibration(path: str | os.PathLike) -> Calibration:
    """Read a calibration JSON file."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    return loads(raw, source=path.name)


def write_calibration(path: str | os.PathLike, calibration: Calibration, *,
                      force: bool = False) -> Path:
    """Write a calibration JSON file atomically; an existing file needs ``force``."""
    return atomic_write(path, dumps(calibration), force=force)


def update_calibration(path: str | os.PathLike, *, material: MaterialCalibration | None = None,
                       projector: ProjectorCalibration | None = None,
                       force: bool = False) -> Calibration:
    """Add a material and/or projector part to a calibration file, keeping the other part.

    A missing file is created.  Replacing a part the file already holds, or
    overwriting a file that is not a calibration, needs ``force``.

    Returns
    -------
    Calibration
        What was written.

    Raises
    ------
    As :func:`merged_calibration`.
    """
    merged = merged_calibration(path, material=material, projector=projector, force=force)
    write_calibration(path, merged, force=True)
    return merged


def merged_calibration(path: str | os.PathLike, *, material: MaterialCalibration | None = None,
                       projector: ProjectorCalibration | None = None,
                       force: bool = False) -> Calibration:
    """What :func:`update_calibration` would write to ``path``, nothing written (a
    command plans all its files, with their sizes, before the first is written).

    Returns
    -------
    Calibration
        The new part(s) with the part of the existing file they do not replace.

    Raises
    ------
    OutputExistsError
        If the file already holds the part and ``force`` is false.
    FileFormatError
        If the existing file is not a readable calibration and ``force`` is false.
    CalibrationError
        If the projector's intensities do not overlap the material's domain.
    """
    path = Path(path)
    if material is None and projector is None:
        raise CalibrationError("update_calibration needs a material or a projector part to write")
    existing = None
    if path.exists():
        try:
            existing = read_calibration(path)
        except FileFormatError:
            if not force:
                raise
    if existing is not None and not force:
        for name, new in (("material", material), ("projector", projector)):
            if new is not None and getattr(existing, name) is not None:
                raise OutputExistsError(
                    f"{path} already holds a {name} calibration; pass --force to replace it")
    if existing is not None:
        material = material if material is not None else existing.material
        projector = projector if projector is not None else existing.projector
    return Calibration(material, projector)
