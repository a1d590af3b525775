"""``maskgen relax SCENE...``: preview the shape a design takes, by shell relaxation.

SCENE is exactly what made the mask -- a pattern command with its options
(``cone --lambda 0.8 --size 20``), ``disk TARGET ...``, or a template TOML.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import click
import numpy as np

from maskgen.errors import MaskgenError, TemplateError
from maskgen.fileio import atomic_write, plan_outputs

FORMATS = (".obj", ".ply", ".png", ".html")


def _scene_values(args: tuple[str, ...]):
    """('onoff', Layout) or ('disk', (values, design)) from the scene arguments."""
    from maskgen.cli import disk as disk_cli
    from maskgen.cli import patterns as pattern_cli
    from maskgen.cli.build import load_template
    from maskgen.cli.layouts import PATTERNS, build_layout

    if not args:
        raise click.UsageError("relax needs a scene: a pattern command with its options, "
                               "'disk TARGET ...', or a template .toml")
    head, rest = args[0], list(args[1:])
    if head.endswith(".toml"):
        pattern, values, _ = load_template(Path(head))
        if rest:
            raise click.UsageError(f"unexpected arguments after the template: {' '.join(rest)}")
        if pattern == "disk":
            return "disk", {**disk_cli.DISK_KEYS, **values}
        return "onoff", build_layout(pattern, values)
    if head == "disk":
        ctx = disk_cli.disk.make_context("maskgen relax disk", rest)
        p = ctx.params
        values = {"target": p["target"], "radius": p["radius"], "hole": p["hole"],
                  "lambda": p["lam_par"], "sin_alpha": p["sin_alpha"],
                  "curvature_radius": p["curvature_radius"], "profile": p["profile"],
                  "columns": p["columns"], "inner_lambda": p["inner_lambda"], "nu": p["nu"],
                  "calibration": p["calibration"], "clip": p["clip"]}
        return "disk", {**disk_cli.DISK_KEYS, **{k: v for k, v in values.items() if v is not None}}
    commands = {c.name: c for c in pattern_cli.COMMANDS}
    if head not in commands:
        raise click.UsageError(f"scene {head!r} must be one of {', '.join(commands)}, disk, or a .toml")
    ctx = commands[head].make_context(f"maskgen relax {head}", rest)
    p = dict(ctx.params)
    p["lambda"] = p.pop("lam_par")
    return "onoff", build_layout(head, {k: v for k, v in p.items() if k in PATTERNS[head]})


def _design(values: dict):
    from maskgen import disk
    from maskgen.cli.disk import build_target, load_calibration, make_design

    if values.get("calibration"):
        calibration, _, _ = load_calibration(values["calibration"])
        d, warnings, _ = make_design(values, calibration)
        return d, warnings
    d = disk.design(build_target(values), values["radius"], nu=values["nu"],
                    hole=values["hole"] or None, inner_lambda=values["inner_lambda"],
                    clip=bool(values["clip"]))
    return d, list(d.warnings)


@click.command(context_settings={"ignore_unknown_options": True, "allow_interspersed_args": False},
               help="""Preview the activated shape of a design by shell relaxation.

Give the scene exactly as it made the mask: a pattern command and its options, 'disk
TARGET' and its options, or a template TOML. The sheet is meshed (edges along every
lit/dark interface), given its target metric, seeded with the exact isometry (pyramid,
saddle, or the disk's forward shape) and relaxed by Newton's method on a stretch + bend
shell energy. Outputs: .obj/.ply meshes (flat reference position kept per vertex, Gauss
curvature and energy density in the PLY) and a .png view coloured by Gauss curvature.

\b
Examples:
  maskgen relax --thickness 0.2 --out output/cone.ply --out output/cone.png cone --lambda 0.8 --size 20
  maskgen relax --report --out output/cap.obj disk sphere --radius 10 --curvature-radius 7
  maskgen relax --quality draft templates/cone.toml""")
@click.option("--thickness", type=float, default=None,
              help="Sheet thickness, mm. [default: 0.02 x the scene length (half the sheet side, or the disk radius)]")
@click.option("--quality", type=click.Choice(["draft", "normal", "fine"]), default="normal", show_default=True,
              help="Mesh size and solver tolerance preset (draft: L/8, 1e-6; normal: L/16, 1e-8; fine: L/32, 1e-9).")
@click.option("--mesh-size", type=float, default=None, help="Element size, mm (overrides --quality's).")
@click.option("--tol", type=float, default=None, help="Relative gradient tolerance (overrides --quality's).")
@click.option("--max-iter", type=int, default=300, show_default=True, help="Newton iteration limit.")
@click.option("--model", type=click.Choice(["shell", "isometry"]), default="shell", show_default=True,
              help="shell: relax; isometry: return the exact isometry (the t -> 0 limit) directly.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the symmetry-breaking perturbation.")
@click.option("--out", "outs", multiple=True, type=click.Path(dir_okay=False),
              help="Output .obj, .ply or .png (repeatable). [default: output/<scene>-shape.ply and .png]")
@click.option("--report", is_flag=True, default=False,
              help="JSON report (convergence, energies, measured shape vs theory) beside the first output, "
                   "as <name>.json (a flag: the scene follows it).")
@click.option("--force", is_flag=True, help="Overwrite existing files.")
@click.argument("scene", nargs=-1, type=click.UNPROCESSED)
@click.pass_context
def relax(ctx, thickness, quality, mesh_size, tol, max_iter, model, seed, outs, report, force, scene):
    from maskgen import __version__
    from maskgen.relax.measure import gauss_curvature
    from maskgen.relax.meshio_out import obj_bytes, ply_bytes
    from maskgen.render.shape_preview import shape_png
    from maskgen.scenes import PRESETS, Model, Quality, disk_scene, layout_scene, measure, run_preview

    kind, obj = _scene_values(tuple(scene))
    warnings: list[str] = []
    if kind == "disk":
        design, warnings = _design(obj)
        name = f"disk-{obj['target']}"
        length = design.radius
    else:
        name = obj.name
        x0, y0, x1, y1 = obj.sheet.bounds
        length = 0.5 * min(x1 - x0, y1 - y0)
    frac, preset_tol = PRESETS[Quality(quality)]
    size = mesh_size if mesh_size is not None else frac * 2 * length
    if not (math.isfinite(size) and 0 < size <= 2 * length):
        raise MaskgenError(f"mesh_size={size!r} mm must be in (0, {2 * length:g}] mm")
    tol = preset_tol if tol is None else tol
    if not (math.isfinite(tol) and 0 < tol < 1):
        raise MaskgenError(f"tol={tol!r} must be in (0, 1)")
    if max_iter < 1:
        raise MaskgenError(f"max_iter={max_iter!r} must be >= 1")
    outs = [Path(p) for p in outs] or [Path("output") / f"{name}-shape.ply", Path("output") / f"{name}-shape.png"]
    for p in outs:
        if p.suffix.lower() not in FORMATS:
            raise click.UsageError(f"--out {p}: the format comes from the extension, one of {', '.join(FORMATS)}")
    rep = outs[0].with_suffix(".json") if report else None
    plan_outputs([*(("--out", p) for p in outs), ("--report", rep)], force=force)
    t = thickness if thickness is not None else 0.02 * length
    t0 = time.perf_counter()
    sc = (disk_scene(design, thickness=t, element_size=size) if kind == "disk"
          else layout_scene(obj, thickness=t, element_size=size))
    click.echo(f"relax {name}: {sc.mesh.n_vertices} vertices, {sc.mesh.n_faces} faces (element "
               f"{size:.3g} mm, min angle {sc.mesh.min_angle_deg:.1f} deg), t = {t:.4g} mm "
               f"(t/L = {t / sc.length_mm:.3g}), start: {sc.start_name}", err=True)

    def progress(it, energy, gnorm):
        click.echo(f"  iteration {it}: energy {energy:.6g}, |grad| {gnorm:.3g}", err=True)

    pv = run_preview(sc, model=Model(model), tol=tol, max_iter=max_iter, seed=seed, callback=progress)
    wall = time.perf_counter() - t0
    res = pv.result
    if res is not None:
        click.echo(f"  {res.status.value}: {res.message}", err=True)
        seed_text = ("flat sheet" if sc.seed_name == "flat" else sc.seed_name
                     if "isometry" in sc.seed_name else f"{sc.seed_name} isometry")
        answered = (f"shell relaxation (stretch + bend) started from the {seed_text}"
                    + (", smoothed" if sc.start is not None else ""))
    else:
        answered = (f"exact {sc.seed_name}" if "isometry" in sc.seed_name
                    else f"exact isometry ({sc.seed_name})") + ", no relaxation"
    measured = measure(pv)
    gauss = gauss_curvature(pv.x, sc.mesh.faces)
    header = f"maskgen {__version__} relax {' '.join(scene)}\nmodel: {answered}"
    for p in outs:
        suffix = p.suffix.lower()
        if suffix == ".obj":
            blob = obj_bytes(pv.x, sc.mesh, header)
        elif suffix == ".ply":
            blob = ply_bytes(pv.x, sc.mesh, gauss, pv.energy_density, header)
        elif suffix == ".html":
            from maskgen.report.design import relax_html

            blob = relax_html(pv, measured, name=name, model=answered,
                              command=f"maskgen relax {' '.join(scene)}", warnings=warnings,
                              parameters={"scene": list(scene), "thickness_mm": t, "quality": quality,
                                          "element_size_mm": size, "tolerance": tol,
                                          "max_iter": max_iter, "model": model, "seed": seed})
        else:
            blob = shape_png(pv.x, sc.mesh.faces, gauss, title=f"{name}: {answered}")
        atomic_write(p, blob, force=force)
        click.echo(f"wrote {p}")
    for key, value in measured.items():
        if key != "tips" and isinstance(value, float):
            click.echo(f"  {key} = {value:.6g}")
    for tip in measured.get("tips", []):
        click.echo(f"  tip at ({tip['x_mm']:.3g}, {tip['y_mm']:.3g}) mm: total curvature "
                   f"{tip['measured_deg']:.3f} deg (predicted {tip['predicted_deg']:.3f})")
    if rep:
        body = {
            "maskgen_version": __version__, "scene": list(scene), "model": answered,
            "converged": bool(res.success) if res is not None else True,
            "status": res.status.value if res is not None else "isometry",
            "message": res.message if res is not None else "exact isometry returned",
            "iterations": res.nit if res is not None else 0,
            "wall_time_s": wall, "solver_time_s": res.wall_time_s if res is not None else 0.0,
            "vertices": sc.mesh.n_vertices, "faces": sc.mesh.n_faces,
            "min_angle_deg": sc.mesh.min_angle_deg, "element_size_mm": size, "quality": quality,
            "tolerance": tol, "thickness_mm": t, "length_mm": sc.length_mm,
            "stretch_energy": pv.stretch_energy, "bend_energy": pv.bend_energy,
            "energy_units": "mu * mm^3 (mu: 3D shear modulus)",
            "final_gradient_norm": res.grad_norm if res is not None else None,
            "final_gradient_relative": res.grad_rel if res is not None else None,
            "measured": measured, "predictions": sc.predictions, "warnings": warnings,
            "outputs": [str(p) for p in outs],
        }
        atomic_write(rep, json.dumps(body, indent=1, default=_jsonable).encode(), force=force)
        click.echo(f"wrote {rep} (report)")
    _exit_for(ctx, res)


def _exit_for(ctx, res) -> None:
    """Exit code from the solver result: 0 converged (or no relaxation), 1 not converged,
    130 interrupted; the files written above hold the last accepted shape either way."""
    from maskgen.relax.solver import RelaxStatus

    if res is None or res.status is RelaxStatus.CONVERGED:
        return
    if res.status is RelaxStatus.INTERRUPTED:
        click.echo(f"maskgen: interrupted after {res.nit} iterations; the files listed above are "
                   "complete and hold the last accepted shape, not a converged one", err=True)
        ctx.exit(130)
    click.echo(f"maskgen: not converged ({res.status.value}: {res.message}); the files listed "
               "above hold the best shape found", err=True)
    ctx.exit(1)


def _jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)
