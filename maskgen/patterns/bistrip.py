"""Bi-strip: a strip lit on one side of a join across the director (docs/physics.md §3.5).

The strip runs along the director (x), ``width`` (along x) by ``height`` (across,
along y) mm, centred at the origin; the join crosses it along y at x = 0 and the side
``lit_side`` is lit::

    zigzag join (teeth = 3)            straight join (incompatible)
    +------\\--------+                  +-------|-------+
    | dark  >  lit  |                  | dark  |  lit  |
    |      /        |                  |       |       |
    +-----<---------+                  +-------|-------+

Zig-zag segments alternate between +theta and -theta to the director, with tooth
pitch ``p`` along y and amplitude ``p / (2 gamma)`` along x: compatible, with tips of
deficit +Omega/2 where the join points into the lit side and surplus where it points
into the dark side.  The straight join changes length by lambda_perp on activation: it
has no isometry, and the layout says so (``compatible=False``).
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from shapely.geometry import Polygon, box

from maskgen.errors import PatternError
from maskgen.layout import Layout, find_tips
from maskgen.material import Material
from maskgen.params import Param
from maskgen.patterns._checks import positive_count, positive_length
from maskgen.patterns.registry import Pattern, material_params, register, sheet_params


#: Most zig-zag teeth across a strip, by --teeth or --pitch (100,000 took 63 s).
MAX_TEETH = 10_000


def zigzag_join(width: float, pitch: float, gamma: float) -> np.ndarray:
    """Vertices ``(K, 2) float64`` of a zig-zag from y = -width/2 to +width/2 about x = 0.

    Teeth of ``pitch`` mm along y; a partial last tooth is cut at the edge along its
    own (compatible) direction.
    """
    if math.isinf(gamma):  # nu = 0: theta = 90 deg, the straight join is the compatible one
        return np.array([[0.0, -width / 2], [0.0, width / 2]])
    half_amp = pitch / (4 * gamma)
    n_half = math.ceil(width / (pitch / 2) - 1e-9)
    k = np.arange(n_half + 1)
    y = -width / 2 + k * (pitch / 2)
    x = np.where(k % 2 == 0, -half_amp, half_amp)
    if y[-1] > width / 2:  # cut the last segment where it meets the edge
        t = (width / 2 - y[-2]) / (y[-1] - y[-2])
        x[-1] = x[-2] + t * (x[-1] - x[-2])
        y[-1] = width / 2
    y[-1] = width / 2
    return np.column_stack([x, y])


def bistrip(*, lam_par: float = 0.9, nu: float = 0.5, width: float = 40.0,
            height: float = 10.0, join: Literal["zigzag", "straight"] = "zigzag",
            teeth: int | None = 4, pitch: float | None = None,
            lit_side: Literal["right", "left"] = "right") -> Layout:
    """Bi-strip with a zig-zag (compatible) or straight (incompatible) join.

    Parameters
    ----------
    lam_par, nu : float
        Material the join is snapped for.
    width : float
        Strip length along the director (x), mm.
    height : float
        Strip width across the director (y, the join's span), mm.
    join : {"zigzag", "straight"}
    teeth : int, optional
        Whole teeth across the strip (pitch = height / teeth).
    pitch : float, optional
        Tooth pitch along y, mm; overrides ``teeth`` (a partial last tooth is cut).
    lit_side : {"right", "left"}
        Which half (x > 0 or x < 0) is lit.
    """
    material = Material(lam_par, nu)
    span_x = positive_length("width", width)
    span_y = positive_length("height", height)
    if join not in ("zigzag", "straight"):
        raise PatternError(f"join={join!r} must be 'zigzag' or 'straight'")
    if lit_side not in ("right", "left"):
        raise PatternError(f"lit_side={lit_side!r} must be 'right' or 'left'")
    if pitch is not None:
        pitch = positive_length("pitch", pitch, upper=span_y, lower=0.0)  # <= one tooth across
        if span_y / pitch > MAX_TEETH * (1 + 1e-9):  # the cap --teeth has, also for --pitch
            raise PatternError(f"pitch={pitch:g} mm gives {span_y / pitch:.3g} teeth across "
                               f"height={span_y:g} mm; at most {MAX_TEETH} (pitch >= "
                               f"{span_y / MAX_TEETH:g} mm)")
    else:
        teeth = positive_count("teeth", 4 if teeth is None else teeth, upper=MAX_TEETH)
        pitch = span_y / teeth
    gamma = material.gamma
    sheet = box(-span_x / 2, -span_y / 2, span_x / 2, span_y / 2)
    params = {"lambda_par": lam_par, "nu": nu, "width_mm": span_x, "height_mm": span_y,
              "join": join, "pitch_mm": pitch, "lit_side": lit_side}
    if join == "zigzag":
        params["teeth"] = span_y / pitch
        line = zigzag_join(span_y, pitch, gamma)
        amplitude = float(np.ptp(line[:, 0]))
        if amplitude >= span_x / 2:
            raise PatternError(
                f"pitch={pitch:g} mm gives a zig-zag {amplitude:g} mm deep, more than half "
                f"the strip width {span_x:g} mm; use more teeth (pitch <= "
                f"{span_x * gamma:g} mm)"
            )
    else:
        line = np.array([[0.0, -span_y / 2], [0.0, span_y / 2]])
    end = span_x / 2 if lit_side == "right" else -span_x / 2
    ring = [*map(tuple, line), (end, span_y / 2), (end, -span_y / 2)]
    lit = Polygon(ring)
    tips = find_tips(lit, sheet, material)
    omega = material.cone_deficit_rad
    predictions = {
        "omega_rad": omega,
        "omega_deg": math.degrees(omega),
        "tip_angle_rad": omega / 2 if join == "zigzag" and not math.isinf(gamma) else 0.0,
        "join_depth_mm": float(np.ptp(line[:, 0])),
        "isometry": "faceted bottleneck" if join == "zigzag" else "none (incompatible join)",
    }
    notes = ()
    if join == "straight" and not math.isinf(gamma):
        notes = ("INCOMPATIBLE: the straight join changes length by lambda_perp on "
                 "activation; it is built for comparison only.",)
    return Layout(name="bistrip", sheet=sheet, lit=lit, material=material,
                  params=params, predictions=predictions, tips=tips,
                  compatible=(join == "zigzag" or math.isinf(gamma)), notes=notes)


def _prepare(v: dict, given: frozenset) -> dict:
    """``size`` sets whichever of width and height was not given."""
    width = v["size"] if v["size"] is not None and "width" not in given else v["width"]
    height = v["size"] if v["size"] is not None and "height" not in given else v["height"]
    return {"lam_par": v["lambda_par"], "nu": v["nu"], "width": width, "height": height,
            "join": v["join"], "teeth": v["teeth"], "pitch": v["pitch"], "lit_side": v["lit_side"]}


register(Pattern(
    "bistrip", bistrip,
    (*material_params(), *sheet_params(None, 40.0, 10.0),
     Param("join", str, "zigzag", choices=("zigzag", "straight"), help="Join shape.",
           builder_checks=True),
     Param("teeth", int, 4, low=1, high=MAX_TEETH, help="Whole zig-zag teeth across the strip.",
           builder_checks=True),
     Param("pitch", float, None, unit="mm", low=0, low_open=True, builder_checks=True,
           help="Tooth pitch along y, mm (overrides --teeth; at most 10000 teeth)."),
     Param("lit_side", str, "right", choices=("right", "left"), builder_checks=True,
           help="Which half is lit (x > 0 or x < 0).")),
    summary="Bi-strip: a strip (width along the director, height across) lit on one side of "
            "a join. The zig-zag join at +-theta is compatible; the straight join is not "
            "(built for comparison and labelled INCOMPATIBLE).",
    example="maskgen bistrip --lambda 0.8 --width 40 --height 10 --teeth 4 --out output/bistrip.svg",
    prepare=_prepare, sample={"lambda_par": 0.8, "width": 12.0, "height": 4.0, "teeth": 1}))
