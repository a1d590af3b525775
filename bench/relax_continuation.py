"""Thickness-continuation start vs the plain coarse start (not collected by pytest).

``python bench/relax_continuation.py [before|after|both] [draft|normal] [SCENE...]``

Per scene and quality, as ``maskgen relax TEMPLATE --quality Q`` runs it
(:func:`maskgen.scenes.build_scene` then :func:`maskgen.scenes.run_scene`): the start,
final energy, Newton iterations of the final relaxation, CPU s of the whole call.
``before`` sets :data:`maskgen.scenes.CONTINUATION_FACTOR` to ``None`` (the coarse
start relaxed at the real thickness only), ``after`` keeps the shipped value.
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from relax_scenes import SCENES, source  # noqa: E402

SCENES = {**SCENES, "spiral": ("spiral.toml", {}), "snap azimuthal": ("snap-azimuthal.toml", {})}


def run(name: str, quality: str, mode: str) -> dict:
    import maskgen.scenes as sc
    import relax_scenes

    relax_scenes.SCENES.update(SCENES)
    saved = sc.CONTINUATION_FACTOR
    if mode == "before":
        sc.CONTINUATION_FACTOR = None
    try:
        src = source(name)
        cpu0 = time.process_time()
        settings = sc.relax_settings(src, quality=quality)
        scene = sc.build_scene(src, settings)
        shape = sc.run_scene(scene, settings)
        cpu = time.process_time() - cpu0
    finally:
        sc.CONTINUATION_FACTOR = saved
    res = shape.preview.result
    return {"scene": name, "quality": quality, "mode": mode, "vertices": scene.mesh.n_vertices,
            "start": scene.start_name, "energy": res.energy, "nit": res.nit, "cpu": cpu,
            "status": res.status.value}


def main(argv):
    modes = ["before", "after"]
    if argv and argv[0] in ("before", "after", "both"):
        modes = modes if argv[0] == "both" else [argv[0]]
        argv = argv[1:]
    quality = "normal"
    if argv and argv[0] in ("draft", "normal", "fine"):
        quality, argv = argv[0], argv[1:]
    for name in argv or ["spiral"]:
        for mode in modes:
            r = run(name, quality, mode)
            print(f"| {r['scene']} | {r['quality']} | {r['mode']} | {r['vertices']} | {r['start']} | "
                  f"{r['energy']:.6g} | {r['nit']} | {r['cpu']:.2f} | {r['status']} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
