"""A mask file read back for checking: its geometry and the material it was made for.

The material comes from the caller or, where not given, from the maskgen metadata the
file carries (``lambda_par``, ``nu``, ``director_deg``), so ``maskgen check cone.svg``
needs no options for maskgen's own masks.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from shapely.geometry import MultiPolygon, Polygon

from maskgen.errors import FileFormatError, MaskgenError
from maskgen.material import Material
from maskgen.params import Name, named_error


@dataclass(frozen=True)
class MaskFile:
    """``sheet`` and ``lit`` (mm, y up), the ``material`` to judge them by, the
    ``director_rad`` recorded, and the file's ``metadata``."""

    path: Path
    sheet: Polygon
    lit: MultiPolygon
    material: Material
    director_rad: float
    metadata: dict


def read_mask(path: str | os.PathLike, *, lambda_par: float | None = None,
              nu: float | None = None) -> MaskFile:
    """Read a mask (SVG, DXF, GDSII) and the material to check it against.

    ``lambda_par``/``nu`` default to the file's metadata (``nu`` to 0.5 without any).

    Raises
    ------
    FileFormatError
        A missing or unreadable file, or a metadata ``director_deg`` that is no angle.
    MaskgenError
        No ``lambda_par`` given and none in the file.
    """
    from maskgen.render import read_layout

    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"{path}: no such file")
    sheet, lit, meta = read_layout(path)
    meta = meta if isinstance(meta, dict) else {}
    material = meta.get("material", {}) if isinstance(meta.get("material"), dict) else {}
    if lambda_par is None:
        lambda_par = material.get("lambda_par")
        if lambda_par is None:
            raise named_error(MaskgenError, "{} carries no maskgen metadata: give {} (> 0)",
                              path, Name("lambda_par"))
    if nu is None:
        nu = material.get("nu", 0.5)
    director_deg = meta.get("director_deg", 0.0)
    if isinstance(director_deg, bool) or not isinstance(director_deg, (int, float)) or not (
            math.isfinite(director_deg) and -360 <= director_deg <= 360):
        raise FileFormatError(f"{path}: director_deg={director_deg!r} in the metadata must be "
                              "a number of degrees in [-360, 360]")
    return MaskFile(path, sheet, lit, Material(lambda_par, nu), math.radians(director_deg), meta)
