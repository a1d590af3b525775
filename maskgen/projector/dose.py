"""Dose physics per projector mode, and the dose check every run makes.

How a device turns a level into light depends on the mode it is driven in
(docs/dose.md; TI DLPU018 and docs/devices.md):

* **video** -- grey frames through the video input of a projector.  The controller
  applies a gamma-like curve; the grey -> intensity table measured through the video
  input (``maskgen calibrate projector --measured-in video``) is used as measured.
* **patterns** -- DMD pattern modes (binary bit-planes, time-weighted 8-bit patterns,
  dithered 1-bit patterns).  A mirror is on or off; its dose is linear in its
  on-time.  A level ``L`` of a ``b``-bit pattern is on for ``L / (2**b - 1)`` of the
  pattern time, so its time-averaged intensity is ::

      I(L) = I_black + (I_full - I_black) * L / (2**b - 1)                     (1)

  with ``I_full`` the full-on intensity and ``I_black`` the dark-mirror (black level)
  intensity.  A table measured through the video input supplies only ``I_full``
  (its top grey) and ``I_black`` (grey 0); a table measured in a pattern mode
  (``--measured-in patterns``) is used as measured.  Dithered 1-bit frames are linear
  (1) whatever the table, because their local mean is the density of lit mirrors.

A table measured in a pattern mode cannot describe video frames (the video gamma is
not in it): that combination is refused.

The dose check (:func:`dose_check`) recomputes, from the patterns exactly as they will
be shown (their pixels, exposures and repetitions) and the flat field, the dose each
mirror delivers, and compares it with the design's dose over that mirror's footprint
on the sample (intensity x requested exposure).
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Any, Sequence

import numpy as np

from maskgen.errors import CalibrationError

#: Grey-scale steps fail the dose check above these (|relative deviation| median, p95).
MEDIAN_LIMIT = 0.02
P95_LIMIT = 0.05
#: Mirrors closer than this to an edge of the design (projector px) are left out.
EDGE_PX = 2
#: Values per chunk in the level models' vectorised work (bounds their temporaries).
CHUNK = 1 << 18
#: Rows of the design's box the dose check handles at once.
BAND_ROWS = 128
#: Dithered frames are compared as averages over this many mirrors square (the Bayer tile).
DITHER_TILE = 8


class FrameMode(str, Enum):
    """How the device turns levels into light (see the module docstring)."""

    VIDEO = "video"
    PATTERNS = "patterns"


@dataclass(frozen=True, eq=False)
class LevelModel:
    """Level -> time-averaged intensity at the field reference point, for one frame mode.

    Attributes
    ----------
    frame_mode : FrameMode
        The mode the frames are shown in.
    measured_in : str
        How the response was measured: ``"video"``, ``"patterns"`` or ``"none"``
        (no projector calibration: linear, relative or material-range full scale).
    linear : bool
        Levels are linear in on-time, eq. (1) of the module docstring; otherwise the
        response is used as measured.
    full_on_mw_cm2, black_mw_cm2 : float
        Full-on and dark-mirror intensities at the field reference point, mW/cm^2.
    black_measured : bool
        Whether the response was measured at level 0 (else the black level is taken as 0).
    response : ProjectorResponse
        The measured response (used when ``linear`` is false).
    """

    frame_mode: FrameMode
    measured_in: str
    linear: bool
    full_on_mw_cm2: float
    black_mw_cm2: float
    black_measured: bool
    response: Any

    @property
    def name(self) -> str:
        if self.measured_in == "none":
            return "linear (no projector calibration)"
        if self.linear:
            return (f"linear in mirror on-time (full-on and black level from the "
                    f"{self.measured_in}-mode table)")
        return f"measured response ({self.measured_in}-mode table)"

    @property
    def span_mw_cm2(self) -> float:
        return self.full_on_mw_cm2 - self.black_mw_cm2

    def fraction(self, intensity_mw_cm2: np.ndarray) -> np.ndarray:
        """Intensities (mW/cm^2, at the reference point) -> fractions of full level in [0, 1].

        Intensities are clamped into ``[black, full on]`` first (below the black level
        nothing darker can be shown).  Works in chunks of :data:`CHUNK` values, so a
        frame's worth costs one output array.
        """
        i = np.asarray(intensity_mw_cm2, dtype=float)
        out = np.empty(i.shape)
        flat_in, flat_out = i.reshape(-1), out.reshape(-1)
        lo, hi = map(float, self.response.intensity_range_mw_cm2)
        for k in range(0, flat_in.size, CHUNK):
            part = np.clip(flat_in[k:k + CHUNK], self.black_mw_cm2, self.full_on_mw_cm2)
            if self.linear:
                part -= self.black_mw_cm2
                part /= self.span_mw_cm2
            else:
                part = np.asarray(self.response.grey(np.clip(part, lo, hi, out=part), 16),
                                  dtype=float) / 65535.0
            flat_out[k:k + CHUNK] = part
        return out

    def intensity(self, fraction: np.ndarray) -> np.ndarray:
        """Fractions of full level (``level / (2**bits - 1)``) -> time-averaged mW/cm^2.

        Level 0 gives the black level in every model.  Works in chunks, like
        :meth:`fraction`.
        """
        f_all = np.asarray(fraction, dtype=float)
        out = np.empty(f_all.shape)
        flat_in, flat_out = f_all.reshape(-1), out.reshape(-1)
        for k in range(0, flat_in.size, CHUNK):
            f = np.clip(flat_in[k:k + CHUNK], 0.0, 1.0)
            if self.linear:
                f *= self.span_mw_cm2
                f += self.black_mw_cm2
                flat_out[k:k + CHUNK] = f
                continue
            part = np.full(f.shape, self.black_mw_cm2)
            on = f > 0
            if on.any():
                g16 = f[on] * 65535.0
                if hasattr(self.response, "grey_range"):  # measured over part of the scale
                    g16 = np.clip(g16, *self.response.grey_range(16))
                part[on] = np.asarray(self.response.intensity(g16, 16), dtype=float)
            flat_out[k:k + CHUNK] = part
        return out

    def describe(self) -> dict:
        return {"model": self.name, "frame_mode": self.frame_mode.value,
                "measured_in": self.measured_in, "linear_in_on_time": self.linear,
                "full_on_mw_cm2": self.full_on_mw_cm2, "black_level_mw_cm2": self.black_mw_cm2,
                "black_level_measured": self.black_measured}


def level_model(response, frame_mode: FrameMode | str, bits: int = 8, *,
                device_name: str = "the device") -> LevelModel:
    """The level model for ``response`` shown in ``frame_mode`` at ``bits`` per level.

    Parameters
    ----------
    response : ProjectorResponse
        A fitted :class:`~maskgen.calibration.projector.ProjectorCalibration` (with its
        ``measured_in``) or a :class:`~maskgen.calibration.response.LinearResponse`.
    frame_mode : FrameMode
    bits : int
        Bits per level of the frames (1 = on/off or dithered: always linear).

    Raises
    ------
    CalibrationError
        A pattern-mode table used for video frames, or a table that does not reach
        full scale when pattern modes need the full-on intensity.
    """
    try:
        mode = FrameMode(frame_mode)
    except ValueError:
        raise CalibrationError(f"frame_mode={frame_mode!r} must be one of "
                               f"{', '.join(m.value for m in FrameMode)}") from None
    measured = getattr(response, "measured_in", None)
    measured = "none" if measured is None else str(getattr(measured, "value", measured))
    lo, hi = map(float, response.intensity_range_mw_cm2)
    if measured == "patterns" and mode is FrameMode.VIDEO:
        raise CalibrationError(
            f"the projector response was measured in a DMD pattern mode (measured_in='patterns'), "
            f"but {device_name} takes video frames, whose gamma that table does not contain; "
            "measure it through the video input (maskgen calibrate projector --measured-in video)")
    g_lo, g_hi = (response.grey_range(16) if hasattr(response, "grey_range") else (0.0, 65535.0))
    black_measured = measured == "none" or g_lo <= 0.0
    if measured == "none" or mode is FrameMode.VIDEO or (measured == "patterns" and bits > 1):
        linear = measured == "none"
        return LevelModel(mode, measured, linear, hi, lo if black_measured else 0.0,
                          black_measured, response)
    if g_hi < 65535.0 * (1 - 1e-9):
        raise CalibrationError(
            f"the projector table stops at grey {g_hi / 257:.4g} of 255; DMD pattern modes need "
            "the full-on intensity: measure the response up to full scale")
    black = lo if black_measured else 0.0
    if not hi > black:
        raise CalibrationError(f"the projector's full-on intensity {hi:.6g} mW/cm2 is not above its "
                               f"black level {black:.6g} mW/cm2")
    return LevelModel(mode, measured, True, hi, black, black_measured, response)


def _erode(mask: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """``mask`` with every pixel within ``rows`` / ``cols`` of a False pixel cleared."""
    import cv2

    if rows == 0 and cols == 0:
        return mask
    kernel = np.ones((2 * rows + 1, 2 * cols + 1), np.uint8)
    out = cv2.erode(mask.astype(np.uint8), kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return out.astype(bool)


def on_fraction(patterns: Sequence[tuple[np.ndarray, int, int]], box: tuple[slice, slice]
                ) -> tuple[np.ndarray, int]:
    """On-time fraction of each mirror in ``box`` over one pass of ``patterns``.

    ``patterns``: ``(data (H, W), bit depth, exposure us)`` each; a 1-bit pattern's
    mirror is on for the whole exposure, a ``b``-bit pattern's level ``L`` for
    ``L / (2**b - 1)`` of it.  Returns ``(fraction (h, w) float64, pass time us)``.
    """
    total = sum(int(t) for _, _, t in patterns)
    acc = np.zeros(np.asarray(patterns[0][0])[box].shape)
    for data, depth, t in patterns:
        part = np.asarray(data)[box]
        if depth == 1:   # on/off: add the pattern's share where the mirror is on (no temporary)
            np.add(acc, t / total, out=acc, where=part.astype(bool, copy=False))
        else:
            acc += part * (t / (total * ((1 << depth) - 1)))
    return acc, total


def dose_check(*, grey: bool, coverage: np.ndarray, target_mw_cm2: np.ndarray,
               patterns: Sequence[tuple[np.ndarray, int, int]], repetitions: int,
               requested_us: int, model: LevelModel, relative_field: np.ndarray | float,
               rows_per_px: int = 1, dither_tile: int = 0, material=None,
               material_exposure_s: float | None = None) -> dict:
    """Delivered vs designed dose for one step, from the patterns as they will be shown.

    Parameters
    ----------
    grey : bool
        A grey-scale design (the limits apply) or on/off.
    coverage : (H, W) float64
        Area fraction of each mirror inside the lit region (grey: the sheet).
    target_mw_cm2 : (H, W) float64
        Requested intensity averaged over each mirror's footprint x coverage, mW/cm^2.
    patterns : sequence of (data (H, W), depth, exposure_us)
        One pass of the step's exposure block.
    repetitions : int
        Passes.
    requested_us : int
        Exposure the design asks for, us (its intensities are averages over it).
    model : LevelModel
    relative_field : (H, W) float64 or float
        Full-on field relative to the reference point (1 without a flat field).
    rows_per_px : int
        Array rows per column pitch (2 on diamond DMDs), to leave out ``EDGE_PX`` px.
    dither_tile : int
        Dithered frames: both doses are averaged over ``dither_tile`` x ``dither_tile``
        mirrors (the Bayer tile: its average is exact for ordered dithering) and the
        edge margin grows by the tile; 0 for undithered frames.
    material : MaterialCalibration, optional
        For the lambda_par the black-level dose causes on dark regions.
    material_exposure_s : float, optional
        Exposure the material curve was measured with, s (reciprocity: the black dose
        is compared as an intensity over that time).

    Returns
    -------
    dict
        ``delivered_over_design`` statistics (signed median, |.| median and p95, max)
        over mirrors fully inside the design and ``EDGE_PX`` px from its edges, the
        limits and ``passed``; ``black_level`` (dose on dark mirrors, the lambda_par it
        causes and whether it exceeds the material calibration's noise).
    """
    on = coverage > 0
    rows = np.flatnonzero(on.any(axis=1))
    cols = np.flatnonzero(on.any(axis=0))
    out: dict[str, Any] = {"method": "per-mirror dose from the patterns as shown (pixels x "
                                     "exposure x repetitions x flat field, eq. (1) of "
                                     "maskgen.projector.dose), against the design's dose over the "
                                     "mirror's footprint on the sample",
                           "frame_mode": model.frame_mode.value, "model": model.name,
                           "edge_margin_px": EDGE_PX + dither_tile,
                           "averaged_over_mirrors": dither_tile or 1}
    if rows.size == 0:
        return {**out, "mirrors": 0, "passed": True}
    margin_rows, margin_cols = (EDGE_PX + dither_tile) * max(1, rows_per_px), EDGE_PX + dither_tile
    pad = margin_rows + 1
    r0, r1 = max(0, rows[0] - pad), min(coverage.shape[0], rows[-1] + pad + 1)
    c0, c1 = max(0, cols[0] - pad), min(coverage.shape[1], cols[-1] + pad + 1)
    box = (slice(r0, r1), slice(c0, c1))
    total_us = sum(int(t) for _, _, t in patterns)
    t_total_us = total_us * repetitions
    cov_box = coverage[box]
    full = cov_box >= 1.0 - 1e-9
    inner = _erode(full, margin_rows, margin_cols)
    rel_box = relative_field[box] if np.ndim(relative_field) else None
    rel_scalar = None if np.ndim(relative_field) else float(relative_field)
    devs, below, dark_n, dark_rel = [], 0, 0, 0.0
    # row bands of the box: the temporaries stay small, whatever the frame's size; dithered
    # frames are averaged over tiles first, so they take the whole box at once
    band = cov_box.shape[0] if dither_tile else BAND_ROWS
    for b0 in range(0, cov_box.shape[0], band):
        b1 = min(cov_box.shape[0], b0 + band)
        rows_b = slice(r0 + b0, r0 + b1)
        frac, _ = on_fraction(patterns, (rows_b, box[1]))
        cov = cov_box[b0:b1]
        rel = rel_box[b0:b1] if rel_box is not None else rel_scalar
        dark = (frac <= 0) & ((cov > 0) if grey else (cov <= 0))
        dark_n += int(np.count_nonzero(dark))
        if dark.any():
            dark_rel = max(dark_rel, float(np.max(rel[dark])) if rel_box is not None else rel_scalar)
        pick = inner[b0:b1]
        if dither_tile:
            from scipy.ndimage import uniform_filter

            dose = model.intensity(frac) * rel * (t_total_us * 1e-6)       # mJ/cm^2
            ok = full[b0:b1]
            want_i = np.where(ok, target_mw_cm2[rows_b, box[1]] / np.where(ok, cov, 1.0), 0.0)
            dose = uniform_filter(dose, dither_tile, mode="nearest")[pick]
            want_i = uniform_filter(want_i, dither_tile, mode="nearest")[pick]
        else:   # only the compared mirrors, one 1-D array each
            dose = model.intensity(frac[pick])
            dose *= rel[pick] if rel_box is not None else rel
            dose *= t_total_us * 1e-6                                      # mJ/cm^2
            want_i = target_mw_cm2[rows_b, box[1]][pick] / cov[pick]
        del frac
        black_local = model.black_mw_cm2 * (rel[pick] if rel_box is not None else rel)
        reachable = want_i > black_local * (1 + 1e-9)
        below += int(np.count_nonzero((want_i > 0) & ~reachable))
        # float32 is ample for percentiles of a few % and halves the one big array kept
        devs.append((dose[reachable] / (want_i[reachable] * (requested_us * 1e-6)) - 1.0)
                    .astype(np.float32))
    dev = np.concatenate(devs) if devs else np.zeros(0, np.float32)
    del devs
    stats: dict[str, Any] = {"mirrors": int(dev.size), "below_black_level_mirrors": below}
    if dev.size:
        a = np.abs(dev)
        median = float(np.median(dev, overwrite_input=True))
        del dev
        med_abs, p95 = np.percentile(a, [50, 95], overwrite_input=True)
        stats.update({"median": median, "median_abs": float(med_abs), "p95_abs": float(p95),
                      "max_abs": float(a.max())})
    out["delivered_over_design"] = stats
    out["limits"] = {"median_abs": MEDIAN_LIMIT, "p95_abs": P95_LIMIT,
                     "applies": "grey-scale steps" if grey else "grey-scale steps (this step is on/off: "
                                                                  "recorded only)"}
    passed = True
    if grey and stats["mirrors"]:
        passed = stats["median_abs"] <= MEDIAN_LIMIT and stats["p95_abs"] <= P95_LIMIT
    out["passed"] = bool(passed)
    if not dark_n:
        dark_rel = float(np.max(relative_field)) if np.ndim(relative_field) else rel_scalar
    out["black_level"] = black_report(model, dark_n, dark_rel, t_total_us, grey, material,
                                      material_exposure_s)
    return out


def black_report(model: LevelModel, dark_mirrors: int, dark_relative_max: float,
                 t_total_us: int, grey: bool, material, material_exposure_s: float | None) -> dict:
    """Dose on the design's dark mirrors from the black level, and the lambda_par it causes.

    ``dark_mirrors``: level-0 mirrors counted in the design's box; ``dark_relative_max``:
    the brightest full-on field (relative to the reference point) over them.
    """
    dose_max = model.black_mw_cm2 * dark_relative_max * t_total_us * 1e-6
    out: dict[str, Any] = {"black_level_mw_cm2": model.black_mw_cm2,
                           "measured": model.black_measured,
                           "exposed_s": t_total_us * 1e-6, "dark_mirrors_in_box": int(dark_mirrors),
                           "dark_dose_max_mj_cm2": dose_max,
                           "where": "level-0 mirrors inside the sheet" if grey else
                                    "unlit mirrors around the lit region (design box)"}
    if material is None or model.black_mw_cm2 <= 0:
        out.update({"lambda_par": None if material is None else 1.0, "warning": None})
        return out
    exposure_s = material_exposure_s or t_total_us * 1e-6
    equivalent = dose_max / exposure_s
    lo, hi = material.domain_mw_cm2
    lam = float(material.lambda_par(min(max(equivalent, lo), hi)))
    noise = float(material.bins.noise_std)
    shift = 1.0 - lam
    out.update({"equivalent_intensity_mw_cm2": equivalent, "material_exposure_s": exposure_s,
                "lambda_par": lam, "lambda_shift": shift, "material_noise_lambda": noise,
                "warning": (f"the black level ({model.black_mw_cm2:.3g} mW/cm2 for "
                            f"{t_total_us * 1e-6:.4g} s) contracts the dark regions to lambda_par "
                            f"{lam:.4f}, {shift:.2g} below 1: more than the material calibration's "
                            f"noise {noise:.2g}") if shift > noise else None})
    return out


def relative_flat(flat, grid) -> np.ndarray | float:
    """Full-on field relative to the reference point, ``(H, W)``; 1.0 without a flat field."""
    if flat is None:
        return 1.0
    return flat.field / flat.reference(grid)


def rows_per_px(grid) -> int:
    """Array rows per column pitch: 2 on diamond DMDs, 1 on square grids."""
    return 2 if getattr(getattr(grid, "layout", None), "value", "") == "diamond" else 1


def summarise(check: dict) -> str:
    """One line for a terminal."""
    s = check.get("delivered_over_design") or {}
    if not s.get("mirrors"):
        return "dose check: no mirror fully inside the design"
    text = (f"dose check ({check['frame_mode']}): delivered/design - 1 median {100 * s['median']:+.2f} %, "
            f"|.| median {100 * s['median_abs']:.2f} %, p95 {100 * s['p95_abs']:.2f} % over "
            f"{s['mirrors']} mirrors")
    if s.get("below_black_level_mirrors"):
        text += f" ({s['below_black_level_mirrors']} below the black level left out)"
    return text


def step_doses(steps, blocks, setup) -> list[dict]:
    """The dose check of every step of a run.

    ``steps``: prepared steps (``frame``, ``plan``, ``design``); ``blocks``: the
    schedule's blocks (``step``, ``kind``, ``repetitions``, ``patterns`` with ``data``,
    ``depth``, ``exposure_us``); ``setup``: the run's :class:`~maskgen.projector.
    sequence.Setup`.  The patterns are read exactly as they will be packed.
    """
    material = getattr(setup, "material", None)
    exposure_s = getattr(getattr(material, "metadata", None), "exposure_s", None)
    relative = relative_flat(setup.flat, setup.grid)
    out = []
    for i, step in enumerate(steps):
        block = next(b for b in blocks if b.step == i and b.kind == "exposure")
        patterns = [(p.data, p.depth, p.exposure_us) for p in block.patterns]
        out.append(dose_check(grey=step.design.grey, coverage=step.frame.coverage,
                              target_mw_cm2=step.frame.target_mw_cm2, patterns=patterns,
                              repetitions=block.repetitions, requested_us=step.plan.requested_us,
                              model=setup.levels, relative_field=relative,
                              rows_per_px=rows_per_px(setup.grid),
                              dither_tile=0 if setup.options.dither.value == "none" else DITHER_TILE,
                              material=material,
                              material_exposure_s=exposure_s))
    return out
