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
    min_exposure_us  int     shortest single-pattern exposure (a 1-bit pattern), us
    frame_rate_hz    float   input frame rate, Hz
    mm_per_px        float   sample-plane length of one column pitch, mm  } exactly
    homography       3x3     sample mm -> projector-plane px               } one of

and one optional key::

    min_exposure_us_by_bits  [int] x 8   shortest exposure of a 1-, 2-, ... 8-bit
                             pattern, us: non-decreasing, the 1-bit entry equal to
                             min_exposure_us, none beyond max_exposure_us.  A controller
                             shows a b-bit pattern as b bit-planes, so its floor grows
                             with b (DLPC350: 8333 us for 8 bits against 235 us for 1);
                             without the key every depth is taken to need
                             min_exposure_us (see :meth:`Device.min_exposure_for_bits`).

The scale or homography is the fallback geometry when no camera calibration is given:
the sample-plane origin then sits at the centre of the field, x right and y up.
Where each shipped profile's figures come from: ``docs/devices.md``.
"""
from __future__ import annotations

import hashlib
import math
import os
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
        "max_exposure_us", "min_exposure_us", "frame_rate_hz", "mm_per_px", "homography",
        "min_exposure_us_by_bits")
REQUIRED = KEYS[:10]
#: Bit depths a ``min_exposure_us_by_bits`` table covers (one entry each, 1-bit first).
TABLE_BITS = 8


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
    ``min_exposure_us_by_bits`` is ``None`` or 8 exposures, us (entry ``b - 1`` for a
    ``b``-bit pattern).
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
    min_exposure_us_by_bits: tuple[int, ...] | None = None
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

    def min_exposure_for_bits(self, bits: int) -> int:
        """Shortest exposure of one ``bits``-bit pattern, us.

        A bit-plane is a 1-bit pattern (``min_exposure_for_bits(1)``, the profile's
        ``min_exposure_us``); one grey pattern of ``b`` bits needs entry ``b`` of the
        profile's ``min_exposure_us_by_bits``, or ``min_exposure_us`` when the profile
        has no such table.

        Raises
        ------
        ExposureError
            If the device does not take ``bits``-bit patterns.
        """
        bits = self.check_bits(bits)
        if self.min_exposure_us_by_bits is None:
            return self.min_exposure_us
        return self.min_exposure_us_by_bits[bits - 1]

    def describe(self) -> dict:
        """Plain values for manifests (the profile's keys, plus source and checksum)."""
        return {"name": self.name, "width_px": self.width_px, "height_px": self.height_px,
                "pixel_layout": self.pixel_layout.value, "pitch_um": self.pitch_um,
                "bit_depths": list(self.bit_depths), "packing": self.packing.value,
                "max_exposure_us": self.max_exposure_us, "min_exposure_us": self.min_exposure_us,
                "min_exposure_us_by_bits": (None if self.min_exposure_us_by_bits is None
                                            else list(self.min_exposure_us_by_bits)),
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
    by_bits = (_min_exposure_table(source, data["min_exposure_us_by_bits"], min_us, max_us)
               if "min_exposure_us_by_bits" in data else None)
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
        max_exposure_us=max_us, min_exposure_us=min_us, min_exposure_us_by_bits=by_bits,
        frame_rate_hz=_float(source, "frame_rate_hz", data["frame_rate_hz"], 0.0, 1e6, "Hz"),
        mm_per_px=mm_per_px, homography=homography, source=source, sha256=sha256)


def _min_exposure_table(source: str, value: Any, min_us: int, max_us: int) -> tuple[int, ...]:
    """``min_exposure_us_by_bits`` checked: 8 whole us, non-decreasing, from ``min_us`` to ``max_us``."""
    key = "min_exposure_us_by_bits"
    if not isinstance(value, list) or len(value) != TABLE_BITS or any(
            isinstance(t, bool) or not isinstance(t, int) for t in value):
        raise DeviceError(f"{source}: {key}={value!r} must be a list of {TABLE_BITS} integers "
                          "(us for 1-bit .. 8-bit patterns)")
    for bits, t in enumerate(value, start=1):
        if not min_us <= t <= max_us:
            raise DeviceError(f"{source}: {key} entry for {bits} bit(s) is {t} us; must be in "
                              f"[{min_us}, {max_us}] (min_exposure_us, max_exposure_us)")
    if value[0] != min_us:
        raise DeviceError(f"{source}: {key} starts at {value[0]} us but min_exposure_us={min_us}; "
                          "the 1-bit entry must equal min_exposure_us")
    for bits in range(1, TABLE_BITS):
        if value[bits] < value[bits - 1]:
            raise DeviceError(f"{source}: {key} must not decrease with bit depth: "
                              f"{bits + 1} bits {value[bits]} us < {bits} bit(s) {value[bits - 1]} us")
    return tuple(int(t) for t in value)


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


def devices_folder() -> Path:
    """Where named profiles live: ``templates/devices`` of a source checkout when maskgen
    runs from one, else the copies shipped inside the package (``maskgen/data/devices``,
    kept identical to the templates by a test)."""
    package = Path(__file__).resolve().parents[1]
    checkout = package.parent / "templates" / "devices"
    if checkout.is_dir():
        return checkout
    return package / "data" / "devices"


def device_names() -> tuple[str, ...]:
    """The named profiles :func:`resolve_device` knows, sorted."""
    return tuple(sorted(p.stem for p in devices_folder().glob("*.toml")))


def resolve_device(text: str) -> Device:
    """A :class:`Device` from a profile name (:func:`device_names`) or a TOML path.

    >>> resolve_device("lcr4500").width_px
    912
    """
    path = Path(text)
    if path.suffix == ".toml" or path.exists() or os.sep in text or "/" in text:
        return read_device(path)
    candidate = devices_folder() / f"{text}.toml"
    if candidate.exists():
        return read_device(candidate)
    raise DeviceError(f"device {text!r} is neither a profile in templates/devices "
                      f"({', '.join(device_names()) or 'none found'}) nor a .toml file")
