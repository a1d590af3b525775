"""The thickness-continuation start finds the spiral's low branch (issue 11 item 4)."""
from pathlib import Path

from maskgen.patterns.registry import build_layout
from maskgen.scenes import coarse_relaxation, layout_scene
from maskgen.template_values import load_template

TEMPLATE = Path(__file__).resolve().parents[2] / "templates" / "spiral.toml"


def test_continuation_reaches_the_lower_branch_the_flat_start_misses():
    # the spiral template's coarsest draft level (2.5 mm elements, 606 vertices) at t = 0.2 mm:
    # from the flat sheet the relaxation stops at ~0.050, via t = 0.05 mm it reaches ~0.026
    pattern, values, _ = load_template(TEMPLATE)
    scene = layout_scene(build_layout(pattern, values), thickness=0.2, element_size=2.5,
                         coarse_start=False)
    assert scene.start is None and scene.seed_name == "flat"
    kept, direct, text = coarse_relaxation(scene, continuation=True)
    assert direct.energy > 0.045
    assert kept.energy < 0.6 * direct.energy
    assert "kept" in text and "not kept" not in text
    assert kept.x.shape == scene.seed.shape
