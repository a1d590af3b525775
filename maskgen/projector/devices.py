"""Device profiles: what a projector or DMD takes, read from a small TOML file.

A profile (``templates/devices/*.toml``) holds exactly these keys; any other key is
an error, so a typo never silently falls back to a default::

    name             text    display name
    width_px         int     native columns, px
    height_px        int     native rows, px
    pixel_layout     text    "orthogonal" or "diamond" (maskgen.projector.pixels)
    pitch_um         float   mirror/pixel pitch on the chip, um (the record; not used)
    bit_depths       [int]   pattern bit depths the controller accepts, bits (1..8)
    packing          text    "rgb24" (TI: 24 one-bit or 3 eight-bit patterns per 24-bit
                             image), "1bit" (one 1-bit image per bit-plane, Vialux
                             ALP style) or "grey" (a video projector: 8-bit grey frames)
    max_exposure_us  int     longest single-pattern exposure, us
    min_exposure_us  int     shortest single-pattern exposure, us
    frame_rate_hz    float   input frame rate, Hz
    mm_per_px        float   sample-plane length of one column pitch, mm  } exactly
    homography       3x3     sample mm -> projector-plane px               } one of

The scale or homography is the fallback geometry when no camera calibration is given:
the sample-plane origin then sits at the centre of the field, x right and y up.
"""
from __future__ import annotations

import hashlib
import math
import sys
from dataclasses import dataclass
from functools import cached_property
from enum import Enum
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from maskgen.errors import MaskgenError, TemplateError
from maskgen.projector.pixels import PixelLayout, ProjectorGrid

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


class DeviceError(TemplateError):
    """A device profile with unknown keys, missing keys or ill-typed values."""


class ExposureError(MaskgenError, ValueError):
    """An exposure the device cannot show (beyond its per-pattern limits)."""


class Packing(str, Enum):
    """How frames are handed to the controller (see the module docstring)."""

    RGB24 = "rgb24"
    BIT1 = "1bit"
    GREY = "grey"


KEYS = ("name", "width_px", "height_px", "pixel_layout", "pitch_um", "bit_depths", "packing",
        "max_exposure_us", "min_exposure_us", "frame_rate_hz", "mm_per_px", "homography")
REQUIRED = KEYS[:10]


def _int(source: str, key: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise DeviceError(f"{source}: {key}={value!r} must be an integer in [{lo}, {hi}]")
    return int(value)


def _float(source: str, key: str, value: Any, lo: float, hi: float, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not lo < value <= hi:
        raise DeviceError(f"{source}: {key}={value!r} must be a number in ({lo:g}, {hi:g}] {unit}")
    return float(value)


def _choice(source: str, key: str, value: Any, kind: type[Enum]) -> Enum:
    try:
        return kind(value)
    except ValueError:
        allowed = ", ".join(repr(m.value) for m in kind)
        raise DeviceError(f"{source}: {key}={value!r} must be one of {allowed}") from None


@dataclass(frozen=True, eq=False)
class Device:
    """A projector or DMD: native grid, bit depths, packing and exposure limits.

    Build one with :func:`parse_device` / :func:`read_device`; see the module docstring
    for the meaning and unit of every field.  ``homography`` is a ``(3, 3)`` tuple of
    tuples (sample mm -> projector plane px) or ``None`` when ``mm_per_px`` is given.
    """

    name: str
    width_px: int
    height_px: int
    pixel_layout: PixelLayout
    pitch_um: float
    bit_depths: tuple[int, ...]
    packing: Packing
    max_exposure_us: int
    min_exposure_us: int
    frame_rate_hz: float
    mm_per_px: float | None = None
    homography: tuple | None = None
    source: str = "<memory>"
    sha256: str | None = None

    @cached_property
    def grid(self) -> ProjectorGrid:
        """The native grid (built once per device)."""
        return ProjectorGrid(self.width_px, self.height_px, self.pixel_layout)

    def default_homography(self) -> np.ndarray:
        """``(3, 3)`` sample mm -> plane px: the profile's homography, or its scale.

        From ``mm_per_px`` the sample origin is the field centre, x right, y up::

            X = Xc + x / mm_per_px,   Y = Yc - y / mm_per_px
        """
        if self.homography is not None:
            return np.array(self.homography, dtype=float)
        xc, yc = self.grid.field_centre
        k = 1.0 / self.mm_per_px
        return np.array([[k, 0.0, xc], [0.0, -k, yc], [0.0, 0.0, 1.0]])

    def check_bits(self, bits: int) -> int:
        if isinstance(bits, bool) or bits not in self.bit_depths:
            raise ExposureError(f"bits={bits!r} is not a bit depth {self.name} takes; "
                                f"allowed: {', '.join(map(str, self.bit_depths))}")
        return int(bits)

    def describe(self) -> dict:
        """Plain values for manifests (the profile's keys, plus source and checksum)."""
        return {"name": self.name, "width_px": self.width_px, "height_px": self.height_px,
                "pixel_layout": self.pixel_layout.value, "pitch_um": self.pitch_um,
                "bit_depths": list(self.bit_depths), "packing": self.packing.value,
                "max_exposure_us": self.max_exposure_us, "min_exposure_us": self.min_exposure_us,
                "frame_rate_hz": self.frame_rate_hz, "mm_per_px": self.mm_per_px,
                "homography": None if self.homography is None else [list(r) for r in self.homography],
                "source": self.source, "sha256": self.sha256}


def parse_device(data: Mapping[str, Any], source: str = "<device>", sha256: str | None = None) -> Device:
    """A :class:`Device` from a profile's key/value table.

    Raises
    ------
    DeviceError
        For an unknown or missing key, or a value outside its range (the message names
        the file, the key and the allowed values).
    """
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise DeviceError(f"{source}: unknown key(s) {', '.join(unknown)} in device profile; "
                          f"allowed: {', '.join(KEYS)}")
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise DeviceError(f"{source}: device profile is missing {', '.join(missing)}")
    if ("mm_per_px" in data) == ("homography" in data):
        raise DeviceError(f"{source}: give exactly one of mm_per_px (mm) and homography (3x3)")
    name = data["name"]
    if not isinstance(name, str) or not name.strip():
        raise DeviceError(f"{source}: name={name!r} must be a non-empty string")
    width = _int(source, "width_px", data["width_px"], 8, 20000)
    height = _int(source, "height_px", data["height_px"], 8, 20000)
    depths = data["bit_depths"]
    if not isinstance(depths, list) or not depths or any(
            isinstance(b, bool) or not isinstance(b, int) or not 1 <= b <= 8 for b in depths):
        raise DeviceError(f"{source}: bit_depths={depths!r} must be a list of integers in [1, 8]")
    max_us = _int(source, "max_exposure_us", data["max_exposure_us"], 1, 10**12)
    min_us = _int(source, "min_exposure_us", data["min_exposure_us"], 1, max_us)
    homography = None
    mm_per_px = None
    if "homography" in data:
        h = np.asarray(data["homography"], dtype=float) if _is_matrix(data["homography"]) else None
        if h is None or not np.all(np.isfinite(h)) or abs(np.linalg.det(h)) < 1e-12:
            raise DeviceError(f"{source}: homography must be a finite, invertible 3x3 list of lists")
        homography = tuple(tuple(float(v) for v in row) for row in h / h[2, 2])
    else:
        mm_per_px = _float(source, "mm_per_px", data["mm_per_px"], 0.0, 100.0, "mm")
    return Device(
        name=name.strip(), width_px=width, height_px=height,
        pixel_layout=_choice(source, "pixel_layout", data["pixel_layout"], PixelLayout),
        pitch_um=_float(source, "pitch_um", data["pitch_um"], 0.0, 1000.0, "um"),
        bit_depths=tuple(sorted(set(int(b) for b in depths))),
        packing=_choice(source, "packing", data["packing"], Packing),
        max_exposure_us=max_us, min_exposure_us=min_us,
        frame_rate_hz=_float(source, "frame_rate_hz", data["frame_rate_hz"], 0.0, 1e6, "Hz"),
        mm_per_px=mm_per_px, homography=homography, source=source, sha256=sha256)


def _is_matrix(value: Any) -> bool:
    return (isinstance(value, list) and len(value) == 3 and all(
        isinstance(r, list) and len(r) == 3 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in r) for r in value))


def read_device(path: str | Path) -> Device:
    """Read and validate a device profile TOML file.

    Raises
    ------
    DeviceError
        If the file is missing, not TOML, or not a valid profile.
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise DeviceError(f"{path}: no such device profile") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise DeviceError(f"{path}: not valid TOML ({exc})") from None
    return parse_device(data, str(path), hashlib.sha256(raw).hexdigest())
