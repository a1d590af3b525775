"""Lab CSV files: material curves and projector power-meter readings.

Material data::

    # comment lines and blank lines are skipped
    intensity_mw_cm2,lambda_par,exposure_s,sample
    0,1.001,1200,S1
    10,0.998,1200,S1

``strain`` (= 1 - lambda_par, a fraction) may replace ``lambda_par``; ``exposure_s``
and ``sample`` are optional; other columns are ignored.  Projector data has the
header ``grey,intensity_mw_cm2``.

Spreadsheets in many locales write ``;`` separators and decimal commas
(``0;0,85``): both are accepted, as are a byte-order mark, surrounding whitespace
and quoted fields.  Numbers are parsed with a strict pattern, never evaluated.
Every error is a :class:`~maskgen.errors.CalibrationError` naming the line, the
column and the offending text.
"""
from __future__ import annotations

import csv
import gc
import math
import os
import re
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from maskgen import resources
from maskgen.calibration._fitting import frozen_array
from maskgen.errors import CalibrationError

#: Upper bound on a plausible lambda_par; larger values are almost always per cent.
LAMBDA_PAR_MAX = 2.0
#: Largest projector reading accepted, mW/cm^2 (100 W/cm^2): a larger one is a unit slip.
MAX_INTENSITY_MW_CM2 = 1e5

_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)


@contextmanager
def _no_gc():
    """Pause the cyclic garbage collector: a million rows are millions of small lists,
    and collections triggered by their creation took three quarters of a parse."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


@dataclass(frozen=True, eq=False)
class MaterialData:
    """Measured contraction of a material: one row per sample and intensity.

    Parameters
    ----------
    intensity_mw_cm2 : (N,) float64
        Light intensity at the sample, mW/cm² (>= 0).
    lambda_par : (N,) float64
        Measured stretch along the director (dimensionless, in (0, 2)).
    exposure_s : float or None
        Exposure time shared by every row, s.
    sample : tuple of str or None
        Sample name of each row.
    source : str
        Where the data came from (a file name), used in messages.
    """

    intensity_mw_cm2: np.ndarray
    lambda_par: np.ndarray
    exposure_s: float | None = None
    sample: tuple[str, ...] | None = None
    source: str = "<data>"

    def __post_init__(self) -> None:
        intensity = frozen_array(self.intensity_mw_cm2).reshape(-1)
        lam = frozen_array(self.lambda_par).reshape(-1)
        if intensity.size != lam.size or intensity.size == 0:
            raise CalibrationError(
                f"{self.source}: {intensity.size} intensities and {lam.size} lambda_par values; "
                "need the same number, at least one")
        for name, arr in (("intensity_mw_cm2", intensity), ("lambda_par", lam)):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise CalibrationError(f"{self.source}: point {bad[0]}: "
                                       f"{name}={float(arr[bad[0]])!r} must be finite")
        _check_point(self.source, intensity, intensity < 0, "intensity_mw_cm2", "must be >= 0")
        _check_point(self.source, lam, (lam <= 0) | (lam >= LAMBDA_PAR_MAX), "lambda_par",
                     f"must be in (0, {LAMBDA_PAR_MAX:g})")
        t = self.exposure_s
        if t is not None and not (math.isfinite(t) and t >= 0):
            raise CalibrationError(
                f"{self.source}: exposure_s={t!r} must be a finite number >= 0")
        if self.sample is not None and len(self.sample) != intensity.size:
            raise CalibrationError(
                f"{self.source}: {len(self.sample)} sample names for {intensity.size} points")
        object.__setattr__(self, "intensity_mw_cm2", intensity)
        object.__setattr__(self, "lambda_par", lam)
        if self.exposure_s is not None:
            object.__setattr__(self, "exposure_s", float(self.exposure_s))
        if self.sample is not None:
            object.__setattr__(self, "sample", tuple(str(s) for s in self.sample))


@dataclass(frozen=True, eq=False)
class ProjectorData:
    """Power-meter readings of a projector.

    Parameters
    ----------
    grey : (N,) float64
        Grey level sent to the projector (>= 0, in the measurement's bit depth).
    intensity_mw_cm2 : (N,) float64
        Measured intensity at the sample plane, mW/cm² (>= 0).
    source : str
        Where the data came from, used in messages.
    """

    grey: np.ndarray
    intensity_mw_cm2: np.ndarray
    source: str = "<data>"

    def __post_init__(self) -> None:
        grey = frozen_array(self.grey).reshape(-1)
        intensity = frozen_array(self.intensity_mw_cm2).reshape(-1)
        if grey.size != intensity.size or grey.size == 0:
            raise CalibrationError(
                f"{self.source}: {grey.size} grey levels and {intensity.size} intensities; "
                "need the same number, at least one")
        for name, arr in (("grey", grey), ("intensity_mw_cm2", intensity)):
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                raise CalibrationError(f"{self.source}: point {bad[0]}: "
                                       f"{name}={float(arr[bad[0]])!r} must be finite")
            _check_point(self.source, arr, arr < 0, name, "must be >= 0")
        object.__setattr__(self, "grey", grey)
        object.__setattr__(self, "intensity_mw_cm2", intensity)


def _check_point(source: str, arr: np.ndarray, bad: np.ndarray, name: str, rule: str) -> None:
    idx = np.flatnonzero(bad)
    if idx.size:
        raise CalibrationError(f"{source}: point {idx[0]}: {name}={arr[idx[0]]:.10g} {rule}")


# -- parsing ---------------------------------------------------------------------------
def _table(text: str, source: str) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header names (lower case) and ``(line number, fields)`` of each data row."""
    with _no_gc():
        return _read_table(text, source)


def _read_table(text: str, source: str) -> tuple[list[str], list[tuple[int, list[str]]]]:
    lines = text.lstrip("\ufeff").splitlines()
    if "#" in text:
        content = [(n, line) for n, line in enumerate(lines, start=1)
                   if line.strip() and not line.lstrip().startswith("#")]
    else:
        content = [(n, line) for n, line in enumerate(lines, start=1) if line and not line.isspace()]
    if not content:
        raise CalibrationError(f"{source}: no header line (the file is empty or only comments)")
    header_line = content[0][1]
    delimiter = ";" if ";" in header_line else "\t" if "\t" in header_line else ","
    rows = list(csv.reader([line for _, line in content], delimiter=delimiter,
                           skipinitialspace=True))
    header = [h.strip().strip("\ufeff").lower() for h in rows[0]]
    named = [h for h in header if h]
    duplicates = sorted({h for h in named if named.count(h) > 1})
    if duplicates:
        raise CalibrationError(
            f"{source} line {content[0][0]}: column {duplicates[0]!r} appears twice")
    width = len(header)
    body = "\n".join(line for _, line in content[1:])
    if (all(len(r) == width for r in rows[1:]) and " " not in body
            and (delimiter == "\t" or "\t" not in body)):
        # nothing to strip or pad (the usual machine-written file): the same rows in one pass
        if re.search(rf"^{re.escape(delimiter)}*$", body, re.MULTILINE):
            return header, [(n, r) for (n, _), r in zip(content[1:], rows[1:]) if any(r)]
        return header, [(n, r) for (n, _), r in zip(content[1:], rows[1:])]
    data = []
    for (number, _), fields in zip(content[1:], rows[1:]):
        fields = [f.strip() for f in fields]
        if not any(fields):
            continue  # a row of bare separators
        if len(fields) > len(header) and any(fields[len(header):]):
            hint = (" (with ',' as separator decimals must use '.'; for decimal commas "
                    "separate columns with ';')" if delimiter == "," else "")
            raise CalibrationError(
                f"{source} line {number}: {len(fields)} fields but the header has "
                f"{len(header)} columns{hint}")
        data.append((number, fields + [""] * (len(header) - len(fields))))
    return header, data


def _number(text: str, source: str, line: int, column: str) -> float:
    token = text.strip()
    if token.count(",") == 1 and "." not in token:
        token = token.replace(",", ".")  # decimal comma
    if token == "":
        raise CalibrationError(f"{source} line {line}: column {column} is empty")
    if _NON_FINITE.fullmatch(token):
        raise CalibrationError(
            f"{source} line {line}, column {column}: {text!r} is not a finite number")
    if not _NUMBER.fullmatch(token):
        raise CalibrationError(f"{source} line {line}, column {column}: {text!r} is not a number")
    value = float(token)
    if not math.isfinite(value):
        raise CalibrationError(f"{source} line {line}, column {column}: {text!r} overflows a float")
    return value


def _column(header, data, name, source) -> tuple[np.ndarray, list[int]]:
    k = header.index(name)
    with _no_gc():
        tokens = [f[k] for _, f in data]
        lines = [n for n, _ in data]
        joined = "\n".join(tokens)
        # float() also reads "1_000", "nan" and non-ASCII digits; those go the long way
        if tokens and joined.isascii() and "_" not in joined:
            try:
                values = np.array(tokens, dtype=float)
            except ValueError:
                values = None
            if values is not None and np.all(np.isfinite(values)):
                return values, lines
        return (np.array([_number(f[k], source, n, name) for n, f in data], dtype=float), lines)


def _require(header: list[str], need: list[str], source: str, usage: str) -> None:
    missing = [c for c in need if c not in header]
    if missing:
        found = ", ".join(repr(h) for h in header if h) or "nothing"
        raise CalibrationError(
            f"{source}: missing column {missing[0]!r} (found {found}); the header must be {usage}")


def _check_rows(values, lines, bad, source, column, rule) -> None:
    idx = np.flatnonzero(bad)
    if idx.size:
        raise CalibrationError(
            f"{source} line {lines[idx[0]]}: {column}={values[idx[0]]:.10g} {rule}")


def parse_material_csv(text: str, source: str = "<text>") -> MaterialData:
    """Parse material calibration data from CSV text.

    Parameters
    ----------
    text : str
        CSV content: ``intensity_mw_cm2`` (mW/cm²) and ``lambda_par`` or ``strain``
        (dimensionless); optional ``exposure_s`` (s, the same on every row) and ``sample``.
    source : str
        Name used in messages (usually the file name).

    Returns
    -------
    MaterialData

    Raises
    ------
    CalibrationError
        For a missing column, a field that is not a finite number, a negative
        intensity, lambda_par outside (0, 2) (strain outside (-1, 1)), or
        exposure times that differ between rows.
    """
    usage = "intensity_mw_cm2,lambda_par (or strain)[,exposure_s][,sample]"
    header, data = _table(text, source)
    if "lambda_par" in header and "strain" in header:
        raise CalibrationError(f"{source}: give either a lambda_par or a strain column, not both")
    response = "strain" if "strain" in header and "lambda_par" not in header else "lambda_par"
    _require(header, ["intensity_mw_cm2", response], source, usage)
    if not data:
        raise CalibrationError(f"{source}: no data rows after the header")
    intensity, lines = _column(header, data, "intensity_mw_cm2", source)
    _check_rows(intensity, lines, intensity < 0, source, "intensity_mw_cm2", "must be >= 0")
    values, _ = _column(header, data, response, source)
    if response == "strain":
        lam = 1.0 - values
        _check_rows(values, lines, (lam <= 0) | (lam >= LAMBDA_PAR_MAX), source, "strain",
                    f"gives lambda_par = 1 - strain outside (0, {LAMBDA_PAR_MAX:g}); strain is a "
                    "fraction, not per cent")
    else:
        lam = values
        _check_rows(lam, lines, lam <= 0, source, "lambda_par", "must be > 0")
        _check_rows(lam, lines, lam >= LAMBDA_PAR_MAX, source, "lambda_par",
                    f"must be < {LAMBDA_PAR_MAX:g} (a ratio such as 0.85, not per cent)")
    exposure = None
    if "exposure_s" in header:
        times, _ = _column(header, data, "exposure_s", source)
        _check_rows(times, lines, times < 0, source, "exposure_s", "must be >= 0")
        differs = np.flatnonzero(times != times[0])
        if differs.size:
            k = differs[0]
            raise CalibrationError(
                f"{source} line {lines[k]}: exposure_s={times[k]:g} differs from {times[0]:g} on "
                f"line {lines[0]}; one material curve needs one exposure time (split the file)")
        exposure = float(times[0])
    sample = None
    if "sample" in header:
        k = header.index("sample")
        sample = tuple(f[k] for _, f in data)
    return MaterialData(intensity, lam, exposure, sample, source)


def parse_projector_csv(text: str, source: str = "<text>") -> ProjectorData:
    """Parse projector power-meter data (``grey,intensity_mw_cm2``) from CSV text.

    Parameters
    ----------
    text : str
        CSV content: ``grey`` (grey level, >= 0) and ``intensity_mw_cm2`` (mW/cm², >= 0).
    source : str
        Name used in messages.

    Returns
    -------
    ProjectorData

    Raises
    ------
    CalibrationError
        For a missing column, a field that is not a finite number, or a negative value.
    """
    header, data = _table(text, source)
    _require(header, ["grey", "intensity_mw_cm2"], source, "grey,intensity_mw_cm2")
    if not data:
        raise CalibrationError(f"{source}: no data rows after the header")
    grey, lines = _column(header, data, "grey", source)
    _check_rows(grey, lines, grey < 0, source, "grey", "must be >= 0")
    intensity, _ = _column(header, data, "intensity_mw_cm2", source)
    _check_rows(intensity, lines, intensity < 0, source, "intensity_mw_cm2", "must be >= 0")
    _check_rows(intensity, lines, intensity > MAX_INTENSITY_MW_CM2, source, "intensity_mw_cm2",
                f"must be <= {MAX_INTENSITY_MW_CM2:g} (100 W/cm2, beyond any exposure source)")
    return ProjectorData(grey, intensity, source)


def _read_text(path: str | os.PathLike) -> str:
    path = Path(path)
    resources.require_file_read(path, resources.CSV_BYTES_PER_FILE_BYTE, "reading")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CalibrationError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    for encoding in ("utf-8-sig", "cp1252"):  # Excel on Windows still writes cp1252
        try:
            return raw.decode(encoding)
        except UnicodeDecodeError:
            continue
    raise CalibrationError(f"{path}: not UTF-8 or Windows-1252 text")  # pragma: no cover


def read_material_csv(path: str | os.PathLike) -> MaterialData:
    """Read material calibration data from a CSV file (see :func:`parse_material_csv`)."""
    return parse_material_csv(_read_text(path), source=Path(path).name)


def read_projector_csv(path: str | os.PathLike) -> ProjectorData:
    """Read projector power-meter data from a CSV file (see :func:`parse_projector_csv`)."""
    return parse_projector_csv(_read_text(path), source=Path(path).name)
