"""``maskgen frames SOURCE``: designs -> numbered projector frames plus a manifest."""
from __future__ import annotations

import hashlib
import json
from datetime import datetime, timezone
from pathlib import Path

import click
import numpy as np

from maskgen.disk.calibrated import DISK_KEYS
from maskgen.cli.options import FiniteRange
from maskgen.cli.rerun import PreviousFrames, previous_frames, remove_frames
from maskgen.errors import FileFormatError, TemplateError
from maskgen.fileio import atomic_write, check_writable, plan_outputs, require_output_space

STEP_OPTIONS = {"exposure_s": "--exposure", "dose_mj_cm2": "--dose", "intensity_mw_cm2": "--intensity",
                "offset": "--offset", "rotation_deg": "--rotation", "reset_s": "--reset",
                "wait_s": "--wait", "max_pattern_us": "--max-pattern-exposure", "overrides": "--set"}
#: The library's ranges (maskgen.projector.sequence MAX_STEP_S, MAX_OFFSET_MM, MAX_ROTATION_DEG;
#: flatfield MAX_SMOOTH_PX), repeated so that importing the CLI does not load the projector
#: stack; a test keeps them equal.
MAX_STEP_S, MAX_OFFSET_MM, MAX_ROTATION_DEG, MAX_SMOOTH_PX = 1e6, 1e4, 360.0, 100.0


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _disk_from_report(report: dict, source: str, name: str):
    """A grey-scale design (and its calibration) from a 'maskgen disk --report' sidecar."""
    from maskgen.calibration import from_json_dict
    from maskgen.projector.designs import from_radial_profile

    try:
        prof, design = report["profile"], report["design"]
        R, I = np.asarray(prof["R_mm"], float), np.asarray(prof["intensity_mw_cm2"], float)
        radius, hole = float(design["radius_mm"]), float(design.get("hole_mm") or 0.0)
    except (KeyError, TypeError, ValueError):
        raise FileFormatError(f"{source}: not a grey-scale disk report (no profile R_mm / "
                              "intensity_mw_cm2 and design radius_mm)") from None
    used = report.get("calibration_used") or {}
    calibration = None
    if isinstance(used.get("content"), dict):
        calibration = (from_json_dict(used["content"]), f"{source} (calibration_used)",
                       used.get("sha256"))
    meta = {"pattern": "disk", "source": source, "design": design,
            "calibration": {"source": used.get("source"), "sha256": used.get("sha256")}}
    return from_radial_profile(R, I, radius=radius, hole=hole, name=name, metadata=meta), calibration


def load_design(source: str, overrides: dict):
    """``(ExposureDesign, (calibration, source, sha256) or None)`` from a design file.

    Templates (``templates/*.toml``, ``templates/disk/*.toml``) are built with their
    ``overrides``; masks (.svg/.dxf/.gds) read back as on/off geometry; a grey disk PNG
    needs its sidecar report ``<stem>.json`` (``maskgen disk --report``).
    """
    from maskgen.projector.designs import from_layout, from_outline

    path = Path(source)
    if not path.exists():
        raise FileFormatError(f"design {source}: no such file")
    suffix = path.suffix.lower()
    name = path.stem
    if suffix == ".toml":
        from maskgen.patterns.registry import build_layout
        from maskgen.template_values import load_template, template_keys

        pattern, values, _ = load_template(path)
        keys = template_keys(pattern)
        bad = sorted(set(overrides) - set(keys))
        if bad:
            raise TemplateError(f"{source}: set {', '.join(bad)}: not a key of pattern {pattern!r}")
        values = {**values, **overrides}
        if pattern == "disk":
            return _disk_from_template(values, source, name)
        layout = build_layout(pattern, values)
        meta = {**layout.metadata(), "source": source}
        return from_layout(layout, name=name, metadata=meta), None
    if overrides:
        raise TemplateError(f"design {source}: set applies to templates (.toml), not {suffix} files")
    if suffix in (".svg", ".dxf", ".gds", ".gds2", ".gdsii"):
        from maskgen.render import read_layout

        sheet, lit, meta = read_layout(path)
        return from_outline(sheet, lit, name=name, metadata={"source": source, "file": meta}), None
    if suffix in (".png", ".json"):
        report_path = path if suffix == ".json" else path.with_suffix(".json")
        if not report_path.exists():
            raise FileFormatError(f"design {source}: a PNG is read through its sidecar report "
                                  f"{report_path.name} (maskgen disk --report); give an SVG/DXF/GDS "
                                  "mask for on/off designs")
        try:
            report = json.loads(report_path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise FileFormatError(f"{report_path}: not valid JSON ({exc})") from None
        if isinstance(report, dict) and report.get("kind") == "maskgen-inverse-design":
            from maskgen.design.outputs import exposure_design  # maskgen design --report
            return exposure_design(report, str(report_path), name), None
        return _disk_from_report(report, str(report_path), name)
    raise FileFormatError(f"design {source}: use a template (.toml), a mask (.svg .dxf .gds) or a "
                          "disk PNG with its report")


def _disk_from_template(values: dict, source: str, name: str):
    from maskgen.calibration.sources import load_calibration
    from maskgen.disk.calibrated import make_design
    from maskgen.projector.designs import from_radial_profile

    v = {**DISK_KEYS, **{k: x for k, x in values.items() if x is not None}}
    calibration, cal_source, cal_sha = load_calibration(v["calibration"])
    d, warnings, (lam_lo, lam_hi) = make_design(v, calibration)
    R = np.linspace(d.hole, d.radius, 4097)
    intensity = np.asarray(calibration.lambda_to_intensity(np.clip(d.lambda_at(R), lam_lo, lam_hi)))
    meta = {"pattern": "disk", "source": source, "design": d.describe(), "warnings": warnings,
            "calibration": {"source": cal_source, "sha256": cal_sha}}
    design = from_radial_profile(R, intensity, radius=d.radius, hole=d.hole, name=name, metadata=meta)
    return design, (calibration, cal_source, cal_sha)


def _exposure_default(calibration) -> float | None:
    material = getattr(calibration, "material", None)
    return getattr(getattr(material, "metadata", None), "exposure_s", None) if material else None


def build_setup(spec, device_text, geometry, calibration_text, flat, flat_smooth, mode, bits,
                dither, supersample, led, design_calibration):
    """Device, homography, response, flat field and frame options for a run (+ provenance)."""
    from maskgen.calibration.response import LinearResponse
    from maskgen.calibration.sources import load_calibration
    from maskgen.projector.images import read_image
    from maskgen.projector.devices import resolve_device
    from maskgen.projector.flatfield import flat_from_native, flat_from_photo
    from maskgen.projector.geometry import Homography
    from maskgen.projector.registration import loads_geometry
    from maskgen.projector.sequence import Setup, resolve_mode

    device_text = device_text or spec.device
    if not device_text:
        raise click.UsageError("give --device (a profile name in templates/devices or a .toml path)")
    device = resolve_device(device_text)
    prov: dict = {"device": device.describe()}
    geometry = geometry or spec.geometry
    camera = photo = None
    if geometry:
        gpath = Path(geometry)
        if not gpath.is_file():
            raise FileFormatError(f"geometry {geometry}: {'not a file' if gpath.exists() else 'no such file'}")
        reg = loads_geometry(gpath.read_bytes(), str(gpath))
        d = reg.device if isinstance(reg.device, dict) else {}
        if (d.get("width_px"), d.get("height_px"), d.get("pixel_layout")) != \
                (device.width_px, device.height_px, device.pixel_layout.value):
            raise FileFormatError(f"geometry {geometry} was fitted for {d.get('name')!r}, not {device.name}")
        homography, camera = reg.homography, reg.camera
        if reg.photo is not None and not isinstance(reg.photo, str):
            raise FileFormatError(f"geometry {geometry}: camera photo={reg.photo!r} must be a file name")
        photo = (gpath.parent / reg.photo) if reg.photo else None
        prov["geometry"] = {"source": str(gpath), "sha256": _sha(gpath), "reprojection": reg.fit}
    else:
        homography = Homography(device.default_homography())
        prov["geometry"] = {"source": f"device profile ({'homography' if device.homography else 'mm_per_px'})"}
    calibration_text = calibration_text or spec.calibration
    if calibration_text:
        cal, cal_source, cal_sha = load_calibration(calibration_text)
    elif design_calibration is not None:
        cal, cal_source, cal_sha = design_calibration
    else:
        cal = cal_source = cal_sha = None
    if cal is not None:
        response, units = cal.response, "mW/cm2"
        prov["calibration"] = {"source": cal_source, "sha256": cal_sha,
                               "response": "projector" if cal.projector is not None else
                               "linear, full scale at the top of the material range",
                               "warnings": list(cal.warnings)}
        for w in cal.warnings:  # e.g. a non-monotone curve accepted with --allow-non-monotone
            click.echo(f"warning: {w}")
    else:
        response, units = LinearResponse(1.0), "relative"
        prov["calibration"] = {"source": None, "response": "linear; intensities relative to full on "
                                                            "at the field centre (1 = full on)"}
    flat = flat or spec.flat
    flat_field = None
    if flat:
        image = read_image(flat, "flat")
        grey = image.mean(axis=2) if image.ndim == 3 else image
        if grey.shape == device.grid.shape:
            flat_field = flat_from_native(grey, device.grid, smooth_px=flat_smooth, source=str(flat))
        elif camera is not None:
            flat_field = flat_from_photo(grey, device.grid, homography, camera, smooth_px=flat_smooth,
                                         source=str(flat))
        else:
            raise FileFormatError(f"flat {flat}: a camera photo needs --geometry from a camera "
                                  f"calibration; otherwise give a {device.width_px} x "
                                  f"{device.height_px} px image in projector pixels")
        prov["flat_field"] = {"source": str(flat), "sha256": _sha(Path(flat)), "smooth_px": flat_smooth}
    m, options = resolve_mode(device, mode or spec.mode, bits if bits is not None else spec.bits,
                              dither or spec.dither,
                              supersample if supersample is not None else spec.supersample)
    setup = Setup(device, homography, response, flat_field, m, options, led or spec.led or "uv", units,
                  material=None if cal is None else cal.material)
    prov["units"] = units
    prov["dose_model"] = setup.levels.describe()  # refuses a pattern-mode table for video frames
    return setup, prov, camera, photo, _exposure_default(cal)


def _single_spec(source: str, opts: dict):
    from maskgen.template_values import parse_set
    from maskgen.projector.sequence import SequenceSpec, parse_step

    step = {"design": source}
    if opts["offset"]:
        try:
            step["offset_mm"] = [float(v) for v in opts["offset"].split(",")]
        except ValueError:
            step["offset_mm"] = None
        if step["offset_mm"] is None or len(step["offset_mm"]) != 2 or \
                not all(abs(v) <= MAX_OFFSET_MM for v in step["offset_mm"]):  # also refuses nan
            raise click.UsageError(f"--offset {opts['offset']!r} must be x,y in mm, each in "
                                   f"[{-MAX_OFFSET_MM:g}, {MAX_OFFSET_MM:g}]")
    for key in ("exposure_s", "dose_mj_cm2", "intensity_mw_cm2", "rotation_deg", "reset_s", "wait_s"):
        if opts[key] is not None:
            step[key] = opts[key]
    if opts["max_pattern_us"] is not None:
        step["max_pattern_exposure_us"] = opts["max_pattern_us"]
    if opts["overrides"]:
        step["set"] = parse_set(opts["overrides"])
    return SequenceSpec(source, (parse_step(step, 0, source),))


def _is_sequence(path: Path) -> bool:
    from maskgen.template_values import tomllib

    if path.suffix.lower() != ".toml" or not path.exists():
        return False
    try:
        return "step" in tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise TemplateError(f"{path}: not valid TOML ({exc})") from None


@click.command(help="""Render designs into projector frames: numbered images plus manifest.json.

SOURCE is a sequence (templates/sequences/*.toml: several designs on one sheet, each
with exposure or dose, reset and wait), or one design: a template (templates/*.toml,
templates/disk/*.toml), a mask (.svg .dxf .gds) or a grey disk PNG with its report.
Frames are warped through --geometry (or the profile's scale) in linear intensity,
flat-field corrected (--flat), passed through the projector response (--calibration),
quantised and packed for the device. Nothing is written if any step is refused;
frames are written one by one with the manifest rewritten after each, so an
interrupted run leaves valid frames and a consistent manifest. A rerun with --force
removes the frames the previous manifest listed (and nothing else) before writing.
Progress goes to stderr: a line per step of a sequence, and for a frame that takes
over 2 s a status line (rewritten in place on a terminal, every 10 s in a log).

\b
Examples:
  maskgen frames templates/sequences/three-shapes.toml --out output/frames
  maskgen frames templates/cone.toml --device lcr4500 --exposure 60 --out output/cone""")
@click.argument("source", type=click.Path(dir_okay=False))
@click.option("--device", default=None, help="Device profile: a name in templates/devices or a .toml path.")
@click.option("--geometry", default=None, help="Calibration JSON from 'maskgen projector calibrate'. "
              "[default: the profile's mm_per_px / homography]")
@click.option("--calibration", default=None,
              help="Calibration JSON from 'maskgen calibrate' (projector response, material), or 'demo'.")
@click.option("--flat", default=None, help="Photo of a full-on frame (camera, same pose as --geometry), "
              "or an image in projector pixels.")
@click.option("--flat-smooth", type=FiniteRange(0.0, MAX_SMOOTH_PX), default=2.0, show_default=True,
              help="Gaussian smoothing of the flat field, projector px.")
@click.option("--mode", type=click.Choice(["bitplanes", "grey", "dither"]), default=None,
              help="Bit-planes (binary-weighted exposures), grey patterns, or dithered 1-bit. "
                   "[default: bitplanes for DMDs, grey for video projectors]")
@click.option("--bits", type=int, default=None,
              help="Bits per level. [range: 1-8, those the device takes] [default: the device's deepest]")
@click.option("--dither", type=click.Choice(["none", "ordered", "diffusion"]), default=None,
              help="Quantisation: nearest level, Bayer 8x8, or Floyd-Steinberg (1 bit).")
@click.option("--supersample", type=int, default=None,
              help="Points per mirror side averaged for grey-scale designs. [range: 1-8] [default: 3]")
@click.option("--led", default=None, help="Exposure light source, recorded in the manifest. [default: uv]")
@click.option("--exposure", "exposure_s", type=FiniteRange(0.0, MAX_STEP_S, min_open=True), default=None,
              help="Exposure time, s (one design).")
@click.option("--dose", "dose_mj_cm2", type=FiniteRange(0.0, None, min_open=True), default=None,
              help="Dose, mJ/cm2 (one on/off design).")
@click.option("--intensity", "intensity_mw_cm2", type=FiniteRange(0.0, None, min_open=True), default=None,
              help="Lit intensity of an on/off design, mW/cm2. [default: usable maximum]")
@click.option("--offset", default=None, help="Design origin on the sheet 'x,y', mm.")
@click.option("--rotation", "rotation_deg", type=FiniteRange(-MAX_ROTATION_DEG, MAX_ROTATION_DEG),
              default=None, help="Rotation, deg.")
@click.option("--reset", "reset_s", type=FiniteRange(0.0, MAX_STEP_S), default=None,
              help="Visible-light reset after it, s.")
@click.option("--wait", "wait_s", type=FiniteRange(0.0, MAX_STEP_S), default=None,
              help="Dark wait after it, s.")
@click.option("--max-pattern-exposure", "max_pattern_us", type=click.IntRange(min=1), default=None,
              help="Own cap per pattern, us (at most the device's).")
@click.option("--set", "overrides", multiple=True, metavar="KEY=VALUE", help="Template override (one design).")
@click.option("--out", default="output/frames", show_default=True, type=click.Path(file_okay=False),
              help="Output folder for frame_NNNN.png and manifest.json.")
@click.option("--preview", is_flag=True, help="Also write preview.png: the frames over the calibration photo.")
@click.option("--photo", default=None, help="Photo for --preview. [default: the one in --geometry]")
@click.option("--html", default=None, type=click.Path(dir_okay=False),
              help="Also write the design report (.html): each step's design at true scale, its frame, "
                   "the dose checks, provenance and warnings.")
@click.option("--allow-dose-error", is_flag=True,
              help="Write the frames even if a grey-scale step's delivered dose misses the design "
                   "(|deviation| median > 2 % or p95 > 5 %).")
@click.option("--force", is_flag=True, help="Overwrite existing files.")
def frames(source, device, geometry, calibration, flat, flat_smooth, mode, bits, dither, supersample,
           led, out, preview, photo, html, allow_dose_error, force, **step_opts):
    from maskgen import __version__
    from maskgen._malloc import return_freed_memory

    return_freed_memory()  # frame-sized temporaries: keep resident memory at what is live
    from maskgen.cli.progress import FrameProgress
    from maskgen.projector.manifest import Manifest, pack_images, schedule
    from maskgen.projector.sequence import prepare_step, read_sequence, require_memory

    if led is not None and not led.strip():
        raise click.UsageError(f"--led {led!r} must be a non-empty light-source name")
    src = Path(source)
    if _is_sequence(src):
        given = [flag for key, flag in STEP_OPTIONS.items() if step_opts.get(key) not in (None, ())]
        if given:
            raise click.UsageError(f"{', '.join(given)} apply to one design; set them in the "
                                   "sequence's [[step]] tables")
        spec = read_sequence(src)
    else:
        spec = _single_spec(source, step_opts)
    out = Path(out)
    manifest_path = out / "manifest.json"
    preview_path = out / "preview.png"
    check_writable(manifest_path, force)
    if preview:
        check_writable(preview_path, force)
    if html:
        if Path(html).suffix.lower() != ".html":
            raise click.UsageError(f"--html {html}: the design report is written as .html")
        check_writable(Path(html), force)
    if not force and out.is_dir() and any(out.glob("frame_*.png")):
        raise click.UsageError(f"{out} already holds frame_*.png files; pass --force or use a new --out")
    # no output may be an input (a --photo or --flat inside --out, say), even with --force
    plan_outputs([("--out", manifest_path), ("--preview", preview_path if preview else None),
                  ("--html", html)], force=True,
                 inputs=[source, geometry, flat, photo, calibration, device])
    previous = previous_frames(out) if force else PreviousFrames()  # read before anything is written
    loaded = [load_design(s.design, dict(s.set)) for s in spec.steps]
    design_cal = next((c for _, c in loaded if c is not None), None)
    setup, prov, camera, geometry_photo, default_exposure = build_setup(
        spec, device, geometry, calibration, flat, flat_smooth, mode, bits, dither, supersample,
        led, design_cal)
    photo_img = None  # read before rendering: a bad --photo is refused at once
    if preview:
        photo_path = Path(photo) if photo else geometry_photo
        if camera is None or photo_path is None:
            raise click.UsageError("--preview needs --geometry from a camera calibration (and its "
                                   "photo, or --photo)")
        from maskgen.projector.images import read_image

        photo_img = read_image(photo_path, "--photo")
    require_memory(setup, spec.steps, [d for d, _ in loaded])  # before the first frame is rendered
    prepared = []
    progress = FrameProgress()  # stderr: step lines, and progress of frames over 2 s
    try:
        for k, (s, (design, _)) in enumerate(zip(spec.steps, loaded)):
            report = progress.step(k + 1, len(spec.steps), s.name or design.name)
            step = prepare_step(setup, s, design, default_exposure_s=default_exposure,
                                progress=report)
            progress.done()
            prepared.append(step)
            _report_step(k, len(spec.steps), step, setup)
    finally:
        progress.done()
    provenance = {"maskgen_version": __version__,
                  "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                  "command": f"maskgen frames {source}", "sequence": spec.source, **prov,
                  "mode": setup.mode.value, "led": setup.led,
                  "frame_options": {"bits": setup.options.bits, "dither": setup.options.dither.value,
                                    "supersample": setup.options.supersample}}
    blocks = schedule(prepared, setup)
    doses, failed = _dose_checks(prepared, blocks, setup, allow_dose_error)
    if failed:
        return 1
    page = None
    if html:
        from maskgen.report.frames import frames_html

        page = frames_html(prepared, provenance, doses, material=setup.material)
    manifest = Manifest(provenance, prepared, blocks, setup)
    for entry, dose in zip(manifest.steps, doses):
        entry["checks"] = {**entry["checks"], "dose": dose}
    blob = None
    if photo_img is not None:
        from maskgen.projector.preview import preview_png

        blob = preview_png(photo_img, [(p.design, p.frame) for p in prepared], setup.grid,
                           setup.homography, camera, meta={"maskgen_version": __version__})
    # every image packed (compressed) first, so the run's total size is checked before the
    # first write; they are still written one by one, each followed by the manifest
    images = list(pack_images(blocks, setup, version=__version__))
    require_output_space(_planned_sizes(out, manifest, images, [(preview_path, blob), (html, page)]))
    if blob is not None:
        atomic_write(preview_path, blob, force=force)
        click.echo(f"wrote {preview_path} (registration preview)")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(manifest_path, manifest.dumps(), force=True)
    for note in previous.notes:  # the old manifest is replaced: now its frames can go (maskgen.cli.rerun)
        click.echo(f"warning: {note}")
    removed = remove_frames(out, previous.removable)
    if removed:
        click.echo(f"removed {len(removed)} frame(s) of the previous run ({', '.join(removed)})")
    for record, placed in images:
        if record is not None:
            atomic_write(out / record.file, record.data, force=force)
        manifest.add(record)
        atomic_write(manifest_path, manifest.dumps(), force=True)
        if record is not None:
            steps = sorted({blocks[p.block].step + 1 for p in placed})
            click.echo(f"wrote {out / record.file} ({record.packing}, {record.patterns} pattern(s); "
                       f"step {', '.join(map(str, steps))})")
    manifest.complete = True
    atomic_write(manifest_path, manifest.dumps(), force=True)
    total = manifest.to_dict().get("totals", {})
    click.echo(f"wrote {manifest_path} ({len(manifest.frames)} frame(s), {len(blocks)} block(s), "
               f"{total.get('wall_time_s', 0):.6g} s in all)")
    if page is not None:
        atomic_write(Path(html), page, force=force)
        click.echo(f"wrote {html} (design report)")


def _planned_sizes(out: Path, manifest, images, extra) -> list[tuple[Path, int]]:
    """``(path, bytes)`` of every file of the run in the order written: the preview, the
    manifest (rewritten after each frame: its final size is the largest), the frames and
    the design report."""
    import copy

    final = copy.copy(manifest)
    final.frames = list(manifest.frames)
    for record, _ in images:
        final.add(record)
    final.complete = True
    size = len(final.dumps())
    planned = [(Path(p), len(b)) for p, b in extra[:1] if b is not None]
    planned.append((out / "manifest.json", size))
    planned += [(out / r.file, len(r.data)) for r, _ in images if r is not None]
    planned += [(Path(p), len(b)) for p, b in extra[1:] if p and b is not None]
    return planned


def _dose_checks(prepared, blocks, setup, allow: bool) -> tuple[list[dict], bool]:
    """The dose check of every step, printed (before anything is written); and whether one failed."""
    from maskgen.projector.dose import step_doses, summarise

    failed = False
    doses = step_doses(prepared, blocks, setup)
    for k, (step, dose) in enumerate(zip(prepared, doses)):
        click.echo(f"step {k + 1} {summarise(dose)}")
        warning = (dose.get("black_level") or {}).get("warning")
        if warning:
            click.echo(f"  warning: step {k + 1}: {warning}")
        if not dose["passed"]:
            s = dose["delivered_over_design"]
            text = (f"step {k + 1} ({step.name}): the delivered dose misses the design: |deviation| "
                    f"median {100 * s['median_abs']:.2f} % (limit 2 %), p95 {100 * s['p95_abs']:.2f} % "
                    f"(limit 5 %)")
            if allow:
                click.echo(f"  warning: {text}; written anyway (--allow-dose-error)")
            else:
                click.echo(f"maskgen: error: {text}; nothing written (more bits, a measured "
                           "response, or --allow-dose-error)", err=True)
                failed = True
    return doses, failed


def _report_step(k: int, n: int, step, setup) -> None:
    f, plan = step.frame, step.plan
    unit = "mW/cm2" if setup.units == "mW/cm2" else "x full on"
    head = f"step {k + 1}/{n} {step.name} ({step.design.kind}): usable max {f.usable_max_mw_cm2:.4g} {unit}"
    if plan.lsb_us is not None:
        timing = (f"{plan.bits} bit-planes, LSB {plan.lsb_us} us, x{plan.repetitions} passes")
    else:
        timing = f"{plan.pattern_exposures_us[0]} us x{plan.repetitions}"
    click.echo(f"{head}; {timing} = {plan.full_on_us / 1e6:.6g} s")
    checks = f.checks
    area = checks.get("lit_area") or checks.get("power")
    rt = checks["roundtrip"]
    rt_text = "n/a" if rt["max_relative_error"] is None else f"{100 * rt['max_relative_error']:.3g} %"
    key = "lit area" if "lit_area" in checks else "power"
    click.echo(f"  {key} error {area['relative_error']:+.2e}, round trip max {rt_text} of usable max")
    for w in step.warnings:
        click.echo(f"  warning: {w}")
