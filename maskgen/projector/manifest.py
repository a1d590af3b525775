"""Numbered frame images and the manifest that says how to show them.

:func:`schedule` turns prepared steps into *blocks* (an exposure, a reset, a wait),
each a list of patterns repeated ``repetitions`` times.  :func:`pack_images` packs the
patterns into the device's images as they come (24 one-bit or 3 eight-bit patterns per
24-bit image for ``rgb24``; one image per pattern for ``1bit`` and ``grey``), reusing
an identical pattern already packed, and yields each image once full.  A
:class:`Manifest` grows with every image; the CLI writes the image, then the
manifest, atomically, so an interrupted run leaves valid frames and a manifest that
lists only those, with ``complete: false``.

Manifest (``schema`` ``maskgen-frames``, ``schema_version`` 1)::

    complete      bool      every block written
    provenance    {...}     maskgen version, command, time, device profile (and its
                            sha256), geometry and calibration files (sha256),
                            flat field, units
    bit_order     {...}     bit position -> channel (G0..G7, R0..R7, B0..B7)
    steps         [...]     per step: design parameters and placement, pipeline log
                            (warp, flat_field, response, quantise, packing), checks,
                            exposure plan
    frames        [...]     file, sha256, size, packing, patterns held
    schedule      [...]     blocks in order: step, design, kind (exposure | reset |
                            wait), repetitions, dark_us, patterns [{frame, sha256,
                            bit_position, channel, bit_depth, exposure_us, dark_us, led}]
    totals        {...}     on-time and wall time, us (complete runs)
"""
from __future__ import annotations

import hashlib
import io
import json
from dataclasses import dataclass, field
from typing import Any, Iterator

import numpy as np
from PIL import Image, PngImagePlugin

from maskgen.projector.bitplanes import BIT_NAMES, Mode, bit_planes, pack_bits, pack_bytes
from maskgen.projector.devices import Packing
from maskgen.projector.sequence import PreparedStep, Setup
from maskgen.render._frame import jsonable

SCHEMA = "maskgen-frames"
SCHEMA_VERSION = 1


@dataclass(eq=False)
class Pattern:
    """One pattern of a block: its pixels (1-bit bool or 8-bit uint8) and exposure."""

    data: np.ndarray
    depth: int
    exposure_us: int
    led: str
    block: int
    slot: tuple[int, int] | None = None  # (frame index, bit position) once packed


@dataclass(eq=False)
class Block:
    step: int
    design: str
    kind: str
    repetitions: int = 1
    dark_us: int = 0
    patterns: list[Pattern] = field(default_factory=list)


def schedule(steps: list[PreparedStep], setup: Setup) -> list[Block]:
    """Blocks for every step: exposure (repeated), reset (if any), wait (if any)."""
    blocks: list[Block] = []
    grey = setup.mode is Mode.GREY
    depth = setup.options.bits if grey else 1
    full_on = np.full(setup.grid.shape, (1 << depth) - 1, dtype=np.uint8) if grey else \
        np.ones(setup.grid.shape, dtype=bool)
    for i, step in enumerate(steps):
        b = Block(i, step.name, "exposure", step.plan.repetitions)
        levels = step.frame.levels
        if setup.mode is Mode.BITPLANES:
            planes = bit_planes(levels, step.plan.bits)
            b.patterns = [Pattern(planes[k], 1, t, setup.led, len(blocks))
                          for k, t in enumerate(step.plan.pattern_exposures_us)]
        elif setup.mode is Mode.DITHER:
            b.patterns = [Pattern(levels.astype(bool), 1, step.plan.pattern_exposures_us[0],
                                  setup.led, len(blocks))]
        else:
            b.patterns = [Pattern(levels, step.plan.bits, step.plan.pattern_exposures_us[0],
                                  setup.led, len(blocks))]
        blocks.append(b)
        if step.reset is not None:
            r = Block(i, step.name, "reset", step.reset.repetitions)
            r.patterns = [Pattern(full_on, depth, step.reset.pattern_exposures_us[0],
                                  step.spec.reset_led, len(blocks))]
            blocks.append(r)
        if step.wait_us > 0:
            blocks.append(Block(i, step.name, "wait", 1, step.wait_us))
    return blocks


@dataclass(frozen=True)
class ImageRecord:
    """A frame image ready to write."""

    index: int
    file: str
    data: bytes
    sha256: str
    width_px: int
    height_px: int
    packing: str
    patterns: int


def _png(array: np.ndarray, mode: str, meta: dict) -> bytes:
    if mode == "1":
        image = Image.fromarray(array.astype(bool))
    else:
        image = Image.fromarray(array, mode=None)
    info = PngImagePlugin.PngInfo()
    info.add_itxt("maskgen", json.dumps(meta, separators=(",", ":")))
    out = io.BytesIO()
    image.save(out, format="PNG", pnginfo=info)
    return out.getvalue()


def pack_images(blocks: list[Block], setup: Setup, *, prefix: str = "frame",
                version: str = "") -> Iterator[tuple[ImageRecord | None, list[Pattern]]]:
    """Pack every block's patterns into images; yield ``(image, patterns placed)``.

    ``patterns placed`` are those whose ``slot`` was set since the previous yield (some
    reuse an identical pattern of an earlier image); a final ``(None, [...])`` can carry
    reuses only.
    """
    packing = setup.device.packing
    per_image = 1
    if packing is Packing.RGB24:
        per_image = 3 if setup.mode is Mode.GREY else 24
    seen: dict[bytes, tuple[int, int]] = {}
    pending: list[Pattern] = []   # new data in the image being filled
    placed: list[Pattern] = []
    index = 0

    def emit():
        nonlocal index, pending, placed
        meta = {"maskgen_version": version, "frame": index, "packing": packing.value}
        stack = np.stack([p.data for p in pending])
        if packing is Packing.RGB24:
            rgb = pack_bytes(stack) if setup.mode is Mode.GREY else pack_bits(stack)
            data, kind = _png(rgb, "RGB", {**meta, "bit_order": "G0..G7 R0..R7 B0..B7"}), "rgb24"
        elif pending[0].depth == 1:
            data, kind = _png(stack[0], "1", meta), "1bit"
        else:
            data, kind = _png(stack[0].astype(np.uint8), "L", meta), "grey8"
        h, w = stack.shape[1:3]
        rec = ImageRecord(index, f"{prefix}_{index:04d}.png", data, hashlib.sha256(data).hexdigest(),
                          w, h, kind, len(pending))
        out = (rec, placed)
        index += 1
        pending, placed = [], []
        return out

    for block in blocks:
        for p in block.patterns:
            digest = hashlib.sha256(memoryview(np.ascontiguousarray(p.data)).cast("B"))  # no copy
            digest.update(bytes([p.depth]))
            key = digest.digest()
            if key in seen:
                p.slot = seen[key]
                placed.append(p)
                continue
            position = len(pending) * (8 if p.depth == 8 and packing is Packing.RGB24 else 1)
            p.slot = (index, position if packing is Packing.RGB24 else 0)
            seen[key] = p.slot
            pending.append(p)
            placed.append(p)
            if len(pending) == per_image:
                yield emit()
    if pending:
        yield emit()
    elif placed:
        yield None, placed


class Manifest:
    """The manifest of a run, grown image by image (see the module docstring)."""

    def __init__(self, provenance: dict, steps: list[PreparedStep], blocks: list[Block],
                 setup: Setup):
        self.provenance = provenance
        self.blocks = blocks
        self.frames: list[dict] = []
        self.complete = False
        packing_log = {"stage": "packing", "packing": setup.device.packing.value,
                       "mode": setup.mode.value,
                       "patterns_per_image": 24 if setup.device.packing is Packing.RGB24
                       and setup.mode is not Mode.GREY else (3 if setup.device.packing is Packing.RGB24 else 1)}
        self.steps = [{"index": i, "name": s.name, "design": s.design.describe(),
                       "pipeline": [*s.frame.log, packing_log], "checks": s.frame.checks,
                       "exposure": s.plan.describe(),
                       "reset": None if s.reset is None else {"led": s.spec.reset_led, **s.reset.describe()},
                       "wait_us": s.wait_us, "usable_max_mw_cm2": s.frame.usable_max_mw_cm2,
                       "lit_mw_cm2": s.frame.lit_mw_cm2, "warnings": list(s.warnings)}
                      for i, s in enumerate(steps)]

    def add(self, record: ImageRecord | None) -> None:
        if record is not None:
            self.frames.append({"file": record.file, "sha256": record.sha256,
                                "width_px": record.width_px, "height_px": record.height_px,
                                "packing": record.packing, "patterns": record.patterns})

    def _written(self) -> set[int]:
        return set(range(len(self.frames)))

    def schedule(self) -> list[dict]:
        """Blocks whose every pattern sits in a written frame, in order (stops at the first gap)."""
        written = self._written()
        out = []
        for b in self.blocks:
            if any(p.slot is None or p.slot[0] not in written for p in b.patterns):
                break
            entry: dict[str, Any] = {"step": b.step, "design": b.design, "kind": b.kind,
                                     "repetitions": b.repetitions, "dark_us": b.dark_us}
            entry["patterns"] = [self._pattern(p) for p in b.patterns]
            out.append(entry)
        return out

    def _pattern(self, p: Pattern) -> dict:
        frame = self.frames[p.slot[0]]
        pos = p.slot[1]
        rgb = frame["packing"] == "rgb24"
        channel = (BIT_NAMES[pos] if p.depth == 1 else f"{BIT_NAMES[pos + 7]}:{BIT_NAMES[pos]}") \
            if rgb else ("1-bit" if p.depth == 1 else "grey")
        return {"frame": frame["file"], "sha256": frame["sha256"], "bit_position": pos,
                "channel": channel, "bit_depth": p.depth, "exposure_us": p.exposure_us,
                "dark_us": 0, "led": p.led}

    def to_dict(self) -> dict:
        sched = self.schedule()
        body = {"schema": SCHEMA, "schema_version": SCHEMA_VERSION,
                "complete": self.complete and len(sched) == len(self.blocks),
                "provenance": self.provenance,
                "bit_order": {"positions": list(BIT_NAMES),
                              "note": "24-bit images: bit position p of each pixel; 0-7 green, "
                                      "8-15 red, 16-23 blue, least significant first (TI "
                                      "DLPC350/DLPC900 pattern numbering); 8-bit patterns are "
                                      "G7:G0, R7:R0, B7:B0"},
                "steps": self.steps, "frames": self.frames, "schedule": sched}
        if body["complete"]:
            on = sum(b["repetitions"] * sum(p["exposure_us"] for p in b["patterns"]) for b in sched)
            dark = sum(b["dark_us"] for b in sched)
            body["totals"] = {"pattern_time_us": on, "dark_us": dark, "wall_time_us": on + dark,
                              "wall_time_s": (on + dark) / 1e6}
        return jsonable(body)

    def dumps(self) -> bytes:
        return (json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n").encode()
