"""Conditions of a calibration measurement, stored with every curve."""
from __future__ import annotations

import datetime
import math
import numbers
from dataclasses import dataclass

from maskgen.errors import CalibrationError


@dataclass(frozen=True)
class CalibrationMetadata:
    """Conditions of a measurement; every field is optional.

    Parameters
    ----------
    wavelength_nm : float or None
        Illumination wavelength, nm.
    temperature_c : float or None
        Sample temperature, °C.
    exposure_s : float or None
        Exposure time, s.
    date : str or None
        Measurement date, ISO 8601 (``2024-05-03``).
    sample : str or None
        Sample or batch name(s).
    """

    wavelength_nm: float | None = None
    temperature_c: float | None = None
    exposure_s: float | None = None
    date: str | None = None
    sample: str | None = None

    def __post_init__(self) -> None:
        # upper ends: far infrared, well above any LCE's isotropic point, the longest step
        # maskgen schedules (maskgen.projector.sequence.MAX_STEP_S)
        for name, lo, hi in (("wavelength_nm", 0.0, 1e5), ("temperature_c", -273.15, 1000.0),
                             ("exposure_s", 0.0, 1e6)):
            value = getattr(self, name)
            if value is None:
                continue
            strict = name == "wavelength_nm"
            if (isinstance(value, bool) or not isinstance(value, numbers.Real)
                    or not math.isfinite(value) or value < lo or (strict and value == lo)
                    or value > hi):
                rule = f"{'>' if strict else '>='} {lo:g} and <= {hi:g}"
                raise CalibrationError(f"{name}={value!r} must be a finite number {rule}")
            object.__setattr__(self, name, float(value))
        if self.date is not None:
            try:
                datetime.date.fromisoformat(self.date[:10])
            except (TypeError, ValueError):
                raise CalibrationError(
                    f"date={self.date!r} must be an ISO date such as 2024-05-03") from None
        if self.sample is not None and not isinstance(self.sample, str):
            raise CalibrationError(f"sample={self.sample!r} must be text")

    def as_dict(self) -> dict:
        """Plain ``{name: value}``; ``None`` for what was not given."""
        return {name: getattr(self, name) for name in self.__dataclass_fields__}
