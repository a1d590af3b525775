"""Grey level <-> intensity: the interface every projector response offers.

Grey levels are integers ``0 .. 2**bits - 1`` at a bit depth of 8 or 16 (full scale is
``2**bits - 1``); floats in between are the exact, unrounded inverse.
:class:`LinearResponse` stands in when no projector was calibrated.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Protocol

import numpy as np

from maskgen.calibration import _fitting as fit
from maskgen.errors import CalibrationError

BIT_DEPTHS = (8, 16)


class MeasuredIn(str, Enum):
    """How a projector response was measured (docs/physics.md §6; docs/dose.md).

    ``VIDEO``: grey frames through the video input (HDMI / DisplayPort), where the
    controller applies a gamma-like curve; ``PATTERNS``: levels shown in a DMD pattern
    mode (bit-planes or time-weighted 8-bit patterns), where the dose is set by mirror
    on-time.  A ``VIDEO`` table must not be applied to pattern levels; it still gives
    the full-on intensity and the black level.
    """

    VIDEO = "video"
    PATTERNS = "patterns"


def measured_in(value) -> MeasuredIn:
    """Validate a measurement mode (``"video"`` or ``"patterns"``)."""
    try:
        return MeasuredIn(value)
    except ValueError:
        raise CalibrationError(f"measured_in={value!r} must be one of "
                               f"{', '.join(m.value for m in MeasuredIn)}") from None


def check_bits(bits) -> int:
    """Validate a grey-level bit depth (8 or 16)."""
    if isinstance(bits, bool) or bits not in BIT_DEPTHS:
        raise CalibrationError(f"bits={bits!r} must be 8 or 16")
    return int(bits)


def full_scale(bits: int) -> int:
    """Largest grey level at a bit depth: 255 or 65535."""
    return (1 << check_bits(bits)) - 1


class ProjectorResponse(Protocol):
    """Grey level <-> intensity; implemented by ProjectorCalibration and LinearResponse."""

    @property
    def intensity_range_mw_cm2(self) -> tuple[float, float]: ...

    def intensity(self, grey, bits: int = 8): ...

    def grey(self, intensity_mw_cm2, bits: int = 8): ...


def quantise(grey: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Round grey levels to integers within ``[ceil(lo), floor(hi)]`` (1e-9 slack)."""
    lo_level, hi_level = math.ceil(lo - 1e-9), math.floor(hi + 1e-9)
    if lo_level > hi_level:
        raise CalibrationError(
            f"no integer grey level lies in the deliverable range [{lo:.6g}, {hi:.6g}]")
    return np.clip(np.rint(grey), lo_level, hi_level).astype(np.int64)


@dataclass(frozen=True)
class LinearResponse:
    """Grey level proportional to intensity: ``I = full_scale_mw_cm2 * grey / (2**bits - 1)``.

    Used when no projector was calibrated; full scale is the top of the material's
    calibrated range (issue 3, item 5).

    Parameters
    ----------
    full_scale_mw_cm2 : float
        Intensity at full-scale grey, mW/cm² (> 0).
    """

    full_scale_mw_cm2: float

    def __post_init__(self) -> None:
        f = self.full_scale_mw_cm2
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f) or f <= 0:
            raise CalibrationError(f"full_scale_mw_cm2={f!r} must be a finite number > 0")
        object.__setattr__(self, "full_scale_mw_cm2", float(f))

    @property
    def intensity_range_mw_cm2(self) -> tuple[float, float]:
        return 0.0, self.full_scale_mw_cm2

    def grey_range(self, bits: int = 8) -> tuple[float, float]:
        return 0.0, float(full_scale(bits))

    def intensity(self, grey, bits: int = 8):
        """Intensity (mW/cm²) at grey levels in ``[0, 2**bits - 1]``."""
        arr, scalar = fit.as_float_array(grey, "grey")
        arr = fit.check_in_range(arr, *self.grey_range(bits), "grey", "", f"the {bits}-bit range")
        return fit.shaped(self.full_scale_mw_cm2 * (arr / full_scale(bits)), scalar)

    def grey(self, intensity_mw_cm2, bits: int = 8):
        """Grey level (float) giving an intensity in ``[0, full_scale_mw_cm2]``."""
        arr, scalar = fit.as_float_array(intensity_mw_cm2, "intensity_mw_cm2")
        arr = fit.check_in_range(arr, *self.intensity_range_mw_cm2, "intensity_mw_cm2", " mW/cm2",
                                 "the linear response range")
        return fit.shaped(arr / self.full_scale_mw_cm2 * full_scale(bits), scalar)

    def grey_level(self, intensity_mw_cm2, bits: int = 8):
        """Nearest integer grey level (int64)."""
        return quantise(np.asarray(self.grey(intensity_mw_cm2, bits)), *self.grey_range(bits))
