"""JSON report written beside a mask: parameters, material, predictions, tips, areas."""
from __future__ import annotations

import json
import math
from typing import Any, Mapping

from maskgen.layout import Layout
from maskgen.render._frame import jsonable
from maskgen.render._mask import mask_layout
from maskgen.render.options import RenderOptions


def report_dict(layout: Layout, *, outputs: list[str], options: RenderOptions,
                provenance: Mapping[str, Any]) -> dict:
    """Everything a lab needs to know about a rendered mask, as plain JSON values.

    Parameters
    ----------
    layout : Layout
        The rendered layout.
    outputs : list of str
        Paths of the files written.
    options : RenderOptions
        The options they were rendered with.
    provenance : mapping
        As passed to the renderers (see :func:`maskgen.render.provenance`).

    Returns
    -------
    dict
        ``pattern``, ``parameters``, ``material`` (``theta_deg``/``theta_rad``,
        ``gamma``, ``lambda_perp``, ``omega_rad``/``omega_deg``, ...),
        ``predictions``, ``tips`` (each with ``x_mm, y_mm, angle_rad, angle_deg,
        sign, kind``), ``areas`` (``sheet_mm2, lit_mm2, dark_mm2, lit_fraction``),
        ``interfaces`` (segment count), ``compatible``, ``notes``, ``outputs``,
        ``options``, ``provenance``; with ``options.min_feature_um``, the relieved
        layout's tips and areas and ``relief`` (each tip's Omega before and after,
        the filleted corners; :class:`maskgen.relief.Relief`).  Non-finite numbers (``gamma`` for nu = 0) are the
        strings ``"inf"``/``"nan"``; numpy scalars are plain numbers.
    """
    layout, relief = mask_layout(layout, options)
    sheet_area = float(layout.sheet.area)
    lit_area = float(layout.lit.area)
    report = {
        "pattern": layout.name,
        "parameters": dict(layout.params),
        "material": layout.material.describe(),
        "director_deg": math.degrees(layout.director_rad),
        "predictions": dict(layout.predictions),
        "tips": [tip.as_dict() for tip in layout.tips],
        "areas": {
            "sheet_mm2": sheet_area,
            "lit_mm2": lit_area,
            "dark_mm2": sheet_area - lit_area,
            "lit_fraction": lit_area / sheet_area,
        },
        "interfaces": int(len(layout.interfaces())),
        "compatible": bool(layout.compatible),
        "notes": list(layout.notes),
        "outputs": [str(o) for o in outputs],
        "options": options.as_dict(),
        "tone_statement": options.tone.statement,
        "provenance": dict(provenance),
    }
    if relief is not None:
        report["relief"] = relief.as_dict()
    if layout.director is not None:  # a patterned director (docs/director.md)
        report["director"] = layout.director.describe()
    return jsonable(report)


def report_bytes(layout: Layout, *, outputs: list[str], options: RenderOptions,
                 provenance: Mapping[str, Any]) -> bytes:
    """:func:`report_dict` as indented strict JSON (UTF-8, trailing newline)."""
    data = report_dict(layout, outputs=outputs, options=options, provenance=provenance)
    return (json.dumps(data, indent=2, allow_nan=False, ensure_ascii=False) + "\n").encode("utf-8")
