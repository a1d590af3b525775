"""Where a calibration comes from: a JSON file, or the shipped demonstration curves.

Every design that uses a calibration records its source and the SHA-256 of the bytes it
was read from, so a report says exactly which curves made it.
"""
from __future__ import annotations

import hashlib
from importlib import resources
from pathlib import Path
from typing import Any, NamedTuple

from maskgen.errors import DesignError, FileFormatError

#: The name that selects the shipped demonstration calibration.
DEMO = "demo"


class LoadedCalibration(NamedTuple):
    """A calibration and where it was read from (unpacks as a 3-tuple)."""

    calibration: Any  # maskgen.calibration.Calibration
    source: str
    sha256: str


def load_calibration(source: str | Path | None) -> LoadedCalibration:
    """The calibration in JSON file ``source``, or the shipped demo for ``"demo"``.

    >>> cal, source, sha = load_calibration("demo")
    >>> source, len(sha)
    ('demo', 64)
    """
    from maskgen.calibration import loads, read_calibration

    if source is None:
        raise DesignError("give --calibration cal.json (from 'maskgen calibrate'), or "
                          "--calibration demo for the shipped demonstration curves")
    if str(source) == DEMO:
        raw = resources.files("maskgen").joinpath("data/demo_calibration.json").read_bytes()
        return LoadedCalibration(loads(raw, DEMO), DEMO, hashlib.sha256(raw).hexdigest())
    path = Path(source)
    if not path.exists():
        raise FileFormatError(f"calibration={str(source)!r}: no such file")
    raw = path.read_bytes()
    return LoadedCalibration(read_calibration(path), str(path), hashlib.sha256(raw).hexdigest())
