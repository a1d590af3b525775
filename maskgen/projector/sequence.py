"""Exposure sequences: several designs on one sheet, each with its dose, reset and wait.

A sequence file (``templates/sequences/*.toml``)::

    device = "lcr4500"            # profile name or path; the rest of the header is optional
    geometry = "geometry.json"    # from 'maskgen projector calibrate' (else the profile's scale)
    calibration = "demo"          # from 'maskgen calibrate' (material + projector response)
    flat = "flat.png"             # photo of a full-on frame (flat-field correction)
    mode = "bitplanes"            # "bitplanes", "grey" or "dither"
    bits = 8                      # bits per level
    dither = "none"               # "none", "ordered" or "diffusion"
    supersample = 3               # points per mirror side for grey-scale designs
    led = "uv"                    # light source of the exposures (recorded for the driver)

    [[step]]
    design = "../cone.toml"       # template, mask (.svg/.dxf/.gds) or disk PNG/report
    set = { size = 10.0 }         # template overrides
    offset_mm = [-12.0, 0.0]      # where the design's origin goes on the sheet, mm
    rotation_deg = 0.0            # rotation about the design origin, deg
    exposure_s = 60.0             # exposure, s ...
    # dose_mj_cm2 = 300.0         # ... or dose (on/off designs), mJ/cm^2
    intensity_mw_cm2 = 5.0        # on/off: lit intensity, mW/cm^2 (default: usable maximum)
    reset_s = 5.0                 # visible-light reset after the exposure, s
    reset_led = "green"           # light source of the reset
    wait_s = 30.0                 # dark wait after the step (and its reset), s
    max_pattern_exposure_us = 1000000   # own cap per pattern, us (<= the device's)

Relative paths are relative to the sequence file.  Unknown keys are errors.
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from maskgen.errors import DesignError, TemplateError
from maskgen.projector.bitplanes import MAX_EXPOSURE_US, ExposurePlan, Mode, plan_exposure
from maskgen.projector.designs import ExposureDesign
from maskgen.projector.devices import Device, ExposureError, Packing
from maskgen.projector.dose import FrameMode, LevelModel, level_model
from maskgen.projector.flatfield import FlatField
from maskgen.projector.frames import (Frame, FrameOptions, Progress, Quantiser, finish, in_window,
                                      usable_maximum, warp)
from maskgen.projector.geometry import Homography

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

HEADER_KEYS = ("device", "geometry", "calibration", "flat", "mode", "bits", "dither",
               "supersample", "led", "step")
STEP_KEYS = ("name", "design", "set", "offset_mm", "rotation_deg", "exposure_s", "dose_mj_cm2",
             "intensity_mw_cm2", "reset_s", "reset_led", "wait_s", "max_pattern_exposure_us")
PATH_KEYS = ("geometry", "calibration", "flat")
#: Longest exposure, reset or wait of one step, s (:data:`~maskgen.projector.bitplanes.MAX_EXPOSURE_US`).
MAX_STEP_S = MAX_EXPOSURE_US / 1e6
#: Largest design offset on the sheet, mm (the largest pattern size); rotations are within a turn.
MAX_OFFSET_MM = 10_000.0
MAX_ROTATION_DEG = 360.0


@dataclass(frozen=True)
class StepSpec:
    """One step of a sequence, as written (see the module docstring for units)."""

    design: str
    index: int = 0
    name: str | None = None
    set: Mapping[str, Any] = field(default_factory=dict)
    offset_mm: tuple[float, float] = (0.0, 0.0)
    rotation_deg: float = 0.0
    exposure_s: float | None = None
    dose_mj_cm2: float | None = None
    intensity_mw_cm2: float | None = None
    reset_s: float = 0.0
    reset_led: str = "green"
    wait_s: float = 0.0
    max_pattern_exposure_us: int | None = None


@dataclass(frozen=True)
class SequenceSpec:
    """A parsed sequence: header values (``None`` = not given) and its steps."""

    source: str
    steps: tuple[StepSpec, ...]
    device: str | None = None
    geometry: str | None = None
    calibration: str | None = None
    flat: str | None = None
    mode: str | None = None
    bits: int | None = None
    dither: str | None = None
    supersample: int | None = None
    led: str | None = None


def _number(where: str, key: str, value: Any, lo: float, lo_open: bool, unit: str,
            hi: float = math.inf) -> float:
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value) \
        and (value > lo if lo_open else value >= lo) and value <= hi
    if not ok:
        allowed = (f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]" if math.isfinite(hi)
                   else f"{'>' if lo_open else '>='} {lo:g}")
        raise TemplateError(f"{where}: {key}={value!r} must be a number {allowed}{unit}")
    return float(value)


def _text(where: str, key: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise TemplateError(f"{where}: {key}={value!r} must be a non-empty string")
    return value.strip()


def parse_step(data: Mapping[str, Any], index: int, where: str) -> StepSpec:
    """Validate one ``[[step]]`` table (``where`` names it in messages)."""
    if not isinstance(data, Mapping):
        raise TemplateError(f"{where}: must be a table")
    unknown = sorted(set(data) - set(STEP_KEYS))
    if unknown:
        raise TemplateError(f"{where}: unknown key(s) {', '.join(unknown)}; allowed: "
                            f"{', '.join(STEP_KEYS)}")
    if "design" not in data:
        raise TemplateError(f"{where}: needs design = \"path\" (template, mask or disk output)")
    kw: dict[str, Any] = {"design": _text(where, "design", data["design"]), "index": index}
    if "name" in data:
        kw["name"] = _text(where, "name", data["name"])
    if "set" in data:
        if not isinstance(data["set"], Mapping):
            raise TemplateError(f"{where}: set must be a table of template keys")
        kw["set"] = dict(data["set"])
    if "offset_mm" in data:
        off = data["offset_mm"]
        if not (isinstance(off, list) and len(off) == 2):
            raise TemplateError(f"{where}: offset_mm={off!r} must be [x, y] in mm")
        kw["offset_mm"] = tuple(_number(where, "offset_mm", v, -MAX_OFFSET_MM, False, " mm",
                                        MAX_OFFSET_MM) for v in off)
    if "rotation_deg" in data:
        kw["rotation_deg"] = _number(where, "rotation_deg", data["rotation_deg"], -MAX_ROTATION_DEG,
                                     False, " deg", MAX_ROTATION_DEG)
    for key, unit, hi in (("exposure_s", " s", MAX_STEP_S), ("dose_mj_cm2", " mJ/cm2", math.inf),
                          ("intensity_mw_cm2", " mW/cm2", math.inf)):
        if key in data:
            kw[key] = _number(where, key, data[key], 0.0, True, unit, hi)
    for key in ("reset_s", "wait_s"):
        if key in data:
            kw[key] = _number(where, key, data[key], 0.0, False, " s", MAX_STEP_S)
    if "reset_led" in data:
        kw["reset_led"] = _text(where, "reset_led", data["reset_led"])
    if "max_pattern_exposure_us" in data:
        v = data["max_pattern_exposure_us"]
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise TemplateError(f"{where}: max_pattern_exposure_us={v!r} must be an integer >= 1 us")
        kw["max_pattern_exposure_us"] = v
    if "exposure_s" in kw and "dose_mj_cm2" in kw:
        raise TemplateError(f"{where}: give exposure_s or dose_mj_cm2, not both")
    return StepSpec(**kw)


def parse_sequence(data: Mapping[str, Any], source: str, base: Path | None = None) -> SequenceSpec:
    """A :class:`SequenceSpec` from a sequence file's table; relative paths joined to ``base``.

    Raises
    ------
    TemplateError
        Unknown keys, no steps, or ill-typed values (naming the step and key).
    """
    unknown = sorted(set(data) - set(HEADER_KEYS))
    if unknown:
        raise TemplateError(f"{source}: unknown key(s) {', '.join(unknown)}; allowed: "
                            f"{', '.join(HEADER_KEYS)}")
    steps = data.get("step")
    if not isinstance(steps, list) or not steps:
        raise TemplateError(f"{source}: a sequence needs at least one [[step]] table")
    base = Path(base) if base is not None else None

    def rel(value: str) -> str:
        if base is None or value == "demo" or Path(value).is_absolute():
            return value
        return str(base / value)

    parsed = []
    for i, raw in enumerate(steps):
        spec = parse_step(raw, i, f"{source}: step {i + 1}")
        parsed.append(StepSpec(**{**spec.__dict__, "design": rel(spec.design)}))
    kw: dict[str, Any] = {}
    for key in ("device", "mode", "dither", "led", *PATH_KEYS):
        if key in data:
            value = _text(source, key, data[key])
            kw[key] = rel(value) if key in PATH_KEYS else value
    if kw.get("device") and (kw["device"].endswith(".toml") or "/" in kw["device"]):
        kw["device"] = rel(kw["device"])
    for key in ("bits", "supersample"):
        if key in data:
            v = data[key]
            if isinstance(v, bool) or not isinstance(v, int):
                raise TemplateError(f"{source}: {key}={v!r} must be an integer")
            kw[key] = v
    return SequenceSpec(source, tuple(parsed), **kw)


def read_sequence(path: str | Path) -> SequenceSpec:
    """Read a sequence TOML file (see the module docstring)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TemplateError(f"{path}: no such sequence file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise TemplateError(f"{path}: not valid TOML ({exc})") from None
    return parse_sequence(data, str(path), path.parent)


@dataclass(frozen=True, eq=False)
class Setup:
    """What every step of a run shares.

    ``response`` is a ProjectorResponse; ``units`` is ``"mW/cm2"`` or ``"relative"``
    (no calibration: 1 = full on at the field centre); ``material`` (optional) is the
    material curve, used to say what the black level does to dark regions.
    """

    device: Device
    homography: Homography
    response: Any
    flat: FlatField | None
    mode: Mode
    options: FrameOptions
    led: str = "uv"
    units: str = "mW/cm2"
    material: Any = None  # MaterialCalibration: the lambda_par the black level causes

    @property
    def grid(self):
        return self.device.grid

    @property
    def frame_mode(self) -> FrameMode:
        """Video frames for video projectors; DMD pattern modes (linear in on-time) otherwise."""
        return FrameMode.VIDEO if self.device.packing is Packing.GREY else FrameMode.PATTERNS

    @cached_property
    def levels(self) -> LevelModel:
        """How this run's levels become light (:func:`maskgen.projector.dose.level_model`).

        Raises
        ------
        CalibrationError
            A pattern-mode response used for video frames, or a table short of full scale.
        """
        return level_model(self.response, self.frame_mode, self.options.bits,
                           device_name=self.device.name)


def resolve_mode(device: Device, mode: str | None, bits: int | None, dither: str | None,
                 supersample: int | None = None) -> tuple[Mode, FrameOptions]:
    """Mode and frame options from header/CLI values and the device's defaults.

    Defaults: bit-planes for binary DMDs, grey for video projectors; the device's
    deepest bit depth (1 for dithering).

    Raises
    ------
    ExposureError
        For a combination the device cannot show.
    """
    default = Mode.GREY if device.packing is Packing.GREY else Mode.BITPLANES
    try:
        m = Mode(mode) if mode is not None else default
    except ValueError:
        raise ExposureError(f"mode={mode!r} must be one of "
                            f"{', '.join(x.value for x in Mode)}") from None
    if device.packing is Packing.GREY and m is not Mode.GREY:
        raise ExposureError(f"{device.name} takes grey video frames; mode={m.value!r} needs a DMD "
                            "pattern mode (use mode 'grey')")
    b = 1 if m is Mode.DITHER and bits is None else (bits if bits is not None else max(device.bit_depths))
    if m is Mode.DITHER and b != 1:
        raise ExposureError(f"mode 'dither' shows 1-bit frames; bits={b} does not apply")
    device.check_bits(b)
    if m is Mode.GREY and device.packing is Packing.RGB24 and b != 8:
        raise ExposureError(f"mode 'grey' packs 8-bit patterns into 24-bit images; bits={b} needs "
                            "mode 'bitplanes'")
    d = dither if dither is not None else ("ordered" if m is Mode.DITHER else "none")
    if m is Mode.DITHER and d == "none":
        raise ExposureError("mode 'dither' needs dither 'ordered' or 'diffusion'")
    options = FrameOptions(bits=b, dither=d, supersample=supersample if supersample is not None else 3)
    return m, options


def require_memory(setup: Setup, steps: "list[StepSpec] | tuple[StepSpec, ...]",
                   designs: "list[ExposureDesign]") -> int:
    """Refuse a run whose frames would not fit the memory budget, before any is rendered.

    The estimate (:func:`maskgen.resources.frames_bytes`) counts every step rendered on
    the device's whole grid (``designs``, one per step, tell grey-scale ones, which
    take more) and kept until the frames are written, the bit-planes (or
    dithered and reset patterns) kept for packing, and the dose check or packing on top.

    Raises
    ------
    ResourceError
        Naming the estimate, the budget and what brings the estimate down.
    """
    from maskgen.resources import frames_bytes, require

    grid, n = setup.grid, len(steps)
    per_step = setup.options.bits if setup.mode is Mode.BITPLANES else \
        1 if setup.mode is Mode.DITHER else 0
    patterns = per_step * n + any(s.reset_s > 0 for s in steps)
    per_image = 1
    if setup.device.packing is Packing.RGB24:
        per_image = 3 if setup.mode is Mode.GREY else 24
    dithered = setup.options.dither is not Quantiser.ROUND
    added = frames_bytes(grid.width_px * grid.height_px, [d.grey for d in designs], patterns,
                         per_image, dithered=dithered)
    advice = ["split the sequence into shorter runs"] if n > 1 else []
    if setup.mode is Mode.BITPLANES and setup.options.bits > 1:
        advice.append("lower --bits")
    if dithered and setup.mode is not Mode.DITHER:
        advice.append("use --dither none")
    advice.append("use a device profile with fewer pixels")
    return require(f"rendering {n} step(s) on the {grid.width_px} x {grid.height_px} px {setup.device.name}",
                   added, ", ".join(advice[:-1]) + (" or " if len(advice) > 1 else "") + advice[-1])


@dataclass(frozen=True, eq=False)
class PreparedStep:
    """A step ready to write: its placed design, rendered frame and timing."""

    spec: StepSpec
    design: ExposureDesign
    frame: Frame
    plan: ExposurePlan
    reset: ExposurePlan | None
    wait_us: int
    warnings: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return self.spec.name or self.design.name


def prepare_step(setup: Setup, spec: StepSpec, design: ExposureDesign, *,
                 default_exposure_s: float | None = None,
                 progress: Progress | None = None) -> PreparedStep:
    """Place, render and time one step; everything that can be refused is refused here.

    ``progress(stage, done, total)`` is told how the rendering proceeds
    (:data:`maskgen.projector.frames.Progress`).

    Raises
    ------
    RenderError, ExposureError, DesignError
        A design outside the field, too bright, or an exposure the device cannot show.
    """
    where = f"step {spec.index + 1} ({spec.name or design.name})"
    warnings: list[str] = []
    design = design.placed(spec.offset_mm, spec.rotation_deg)
    if spec.intensity_mw_cm2 is not None:
        if design.grey:
            raise DesignError(f"{where}: intensity_mw_cm2 applies to on/off designs; a grey-scale "
                              "design's intensities come from its calibration")
        design = design.with_lit_intensity(spec.intensity_mw_cm2)
    grid = setup.grid
    warped = warp(design, grid, setup.homography, setup.options.supersample, progress=progress)
    usable, _ = usable_maximum(warped, grid, setup.response, setup.flat)
    if spec.dose_mj_cm2 is not None:
        if design.grey:
            raise DesignError(f"{where}: dose_mj_cm2 applies to on/off designs; give exposure_s")
        if setup.units != "mW/cm2":
            raise DesignError(f"{where}: dose_mj_cm2 needs intensities in mW/cm2: give a "
                              "calibration with a projector response, or exposure_s")
        lit = design.lit_mw_cm2 if design.lit_mw_cm2 is not None else usable
        exposure_s = spec.dose_mj_cm2 / lit
    elif spec.exposure_s is not None:
        exposure_s = spec.exposure_s
        if design.grey and default_exposure_s and abs(exposure_s / default_exposure_s - 1) > 1e-6:
            warnings.append(f"{where}: exposure_s={exposure_s:g} s, but the material curve was "
                            f"measured with {default_exposure_s:g} s exposures")
    elif design.grey and default_exposure_s:
        exposure_s = default_exposure_s
    else:
        raise DesignError(f"{where}: give exposure_s (s) or dose_mj_cm2 (mJ/cm2)")
    if not (math.isfinite(exposure_s) and 0 < exposure_s <= MAX_STEP_S):
        source = (f"dose_mj_cm2={spec.dose_mj_cm2:g} at {lit:.6g} mW/cm2 needs"
                  if spec.dose_mj_cm2 is not None else "the exposure is")
        raise DesignError(f"{where}: {source} {exposure_s:.6g} s; an exposure must be in "
                          f"(0, {MAX_STEP_S:g}] s")
    plan = plan_exposure(max(1, round(exposure_s * 1e6)), setup.mode, setup.options.bits,
                         setup.device, max_pattern_us=spec.max_pattern_exposure_us)

    def stages(w, g, h, f):
        return finish(w, g, h, setup.response, f, setup.options, dose_scale=plan.dose_scale,
                      levels=setup.levels)
    frame = in_window(warped, grid, setup.homography, setup.flat, setup.options, stages,
                      progress=progress)
    if not design.grey and frame.coverage.any() and not frame.levels.any():
        lowest = float(setup.levels.intensity(np.array([1.0 / setup.options.full_level]))[0])
        unit = "mW/cm2" if setup.units == "mW/cm2" else "x full on"
        raise DesignError(f"{where}: a lit intensity of {frame.lit_mw_cm2:.6g} {unit} lights no "
                          f"mirror: the lowest level at {setup.options.bits} bits gives "
                          f"{lowest:.6g} {unit}; raise intensity_mw_cm2")
    reset = None
    if spec.reset_s > 0:
        reset = plan_exposure(max(1, round(spec.reset_s * 1e6)), Mode.DITHER, 1, setup.device,
                              max_pattern_us=spec.max_pattern_exposure_us)
    return PreparedStep(spec, design, frame, plan, reset, round(spec.wait_s * 1e6), tuple(warnings))
