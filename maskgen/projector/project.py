"""One design onto one projector, in one call: ``maskgen frames`` for scripts.

:func:`project` takes a layout or a disk design, a device profile (a name or a TOML),
an exposure, and optionally a calibration; it returns the rendered frames, packed
images and manifest (:class:`Projection`) without writing anything.  The geometry is
the device profile's scale or homography (a camera registration is the CLI's
``--geometry``); there is no flat-field correction.

>>> from maskgen.patterns import cone
>>> p = project(cone(lam_par=0.8, size=10), device="lcr4500", exposure_s=2.0)
>>> p.step.frame.levels.shape, len(p.images) >= 1, p.manifest.to_dict()["complete"]
((1140, 912), True, True)
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from maskgen.errors import DesignError

#: Radial samples of a disk design's intensity profile (as ``maskgen frames`` uses).
DISK_SAMPLES = 4097


@dataclass(frozen=True, eq=False)
class Projection:
    """Frames for one design: the set-up, the prepared step, the packed images and the
    manifest (``manifest.dumps()`` is ``manifest.json``), and the dose check."""

    setup: Any
    step: Any
    blocks: list
    images: list
    manifest: Any
    dose: dict

    def write(self, folder: str | Path, *, force: bool = False) -> list[Path]:
        """Write the frames and ``manifest.json`` into ``folder`` (atomically, never over
        an existing file without ``force``)."""
        from maskgen.fileio import atomic_write, plan_outputs, require_output_space

        folder = Path(folder)
        targets = [folder / r.file for r in self.images] + [folder / "manifest.json"]
        plan_outputs([("folder", t) for t in targets], force=force)
        manifest = self.manifest.dumps()
        require_output_space([(t, len(r.data)) for r, t in zip(self.images, targets)]
                             + [(targets[-1], len(manifest))])
        folder.mkdir(parents=True, exist_ok=True)
        for record, target in zip(self.images, targets):
            atomic_write(target, record.data, force=force)
        atomic_write(targets[-1], manifest, force=force)
        return targets


def exposure_design(source, *, calibration=None, name: str | None = None):
    """``(ExposureDesign, calibration)`` for a Layout or a disk design.

    A disk design (:func:`maskgen.disk.calibrated.design_disk` with a calibration) is
    turned into intensities through its calibration, as ``maskgen frames`` does for a
    disk template.
    """
    from maskgen.layout import Layout
    from maskgen.projector.designs import from_layout, from_radial_profile

    if isinstance(source, Layout):
        return from_layout(source, name=name or source.name), calibration
    if not (hasattr(source, "design") and hasattr(source, "lambda_delivered")):
        raise DesignError(f"project takes a Layout or a disk design, not {type(source).__name__}")
    cal = source.calibration if calibration is None else calibration
    if cal is None:
        raise DesignError("a grey-scale disk needs a calibration (design_disk(..., "
                          "calibration='demo') or calibration=...)")
    d = source.design
    R = np.linspace(d.hole, d.radius, DISK_SAMPLES)
    intensity = np.asarray(cal.lambda_to_intensity(source.lambda_delivered(R)))
    meta = {"pattern": "disk", "design": d.describe(), "warnings": list(source.warnings),
            "calibration": {"source": source.calibration_source, "sha256": source.calibration_sha256}}
    return from_radial_profile(R, intensity, radius=d.radius, hole=d.hole,
                               name=name or f"disk-{source.target}", metadata=meta), cal


def project(source, *, device: str, exposure_s: float | None = None,
            dose_mj_cm2: float | None = None, intensity_mw_cm2: float | None = None,
            calibration=None, mode: str | None = None, bits: int | None = None,
            dither: str | None = None, supersample: int | None = None,
            offset_mm: tuple[float, float] = (0.0, 0.0), rotation_deg: float = 0.0,
            led: str = "uv", name: str | None = None) -> Projection:
    """Render ``source`` into frames for ``device``; nothing is written.

    Parameters are ``maskgen frames``' (seconds, mJ/cm2, mW/cm2, mm, degrees);
    ``calibration`` is a path, ``"demo"`` or a loaded calibration (its projector
    response turns intensities into levels; without one, intensities are relative to
    full on).
    """
    from maskgen import __version__
    from maskgen.calibration.response import LinearResponse
    from maskgen.calibration.sources import load_calibration
    from maskgen.projector.devices import resolve_device
    from maskgen.projector.dose import step_doses
    from maskgen.projector.geometry import Homography
    from maskgen.projector.manifest import Manifest, pack_images, schedule
    from maskgen.projector.sequence import (Setup, StepSpec, parse_step, prepare_step, require_memory,
                                           resolve_mode)

    dev = resolve_device(device) if isinstance(device, str) else device
    if isinstance(calibration, (str, Path)):
        calibration = load_calibration(calibration).calibration
    design, cal = exposure_design(source, calibration=calibration, name=name)
    if cal is not None:
        response, units = cal.response, "mW/cm2"
    else:
        response, units = LinearResponse(1.0), "relative"
    m, options = resolve_mode(dev, mode, bits, dither, supersample)
    setup = Setup(dev, Homography(dev.default_homography()), response, None, m, options, led, units,
                  material=None if cal is None else cal.material)
    step = {"design": design.name, "offset_mm": list(offset_mm), "rotation_deg": rotation_deg}
    for key, value in (("exposure_s", exposure_s), ("dose_mj_cm2", dose_mj_cm2),
                       ("intensity_mw_cm2", intensity_mw_cm2)):
        if value is not None:
            step[key] = value
    spec: StepSpec = parse_step(step, 0, "project")
    require_memory(setup, [spec], [design])
    prepared = prepare_step(setup, spec, design)
    blocks = schedule([prepared], setup)
    dose = step_doses([prepared], blocks, setup)[0]
    provenance = {"maskgen_version": __version__,
                  "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                  "command": "maskgen.project", "device": dev.describe(), "units": units,
                  "mode": setup.mode.value, "led": setup.led,
                  "frame_options": {"bits": options.bits, "dither": options.dither.value,
                                    "supersample": options.supersample}}
    manifest = Manifest(json.loads(json.dumps(provenance, default=str)), [prepared], blocks, setup)
    manifest.steps[0]["checks"] = {**manifest.steps[0]["checks"], "dose": dose}
    images = []
    for record, _ in pack_images(blocks, setup, version=__version__):
        if record is not None:
            images.append(record)
        manifest.add(record)
    manifest.complete = True
    return Projection(setup, prepared, blocks, images, manifest, dose)
