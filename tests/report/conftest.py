"""Reports of each kind, built once per session through the library (no CLI)."""
from __future__ import annotations

import pytest

from maskgen import patterns
from maskgen.render import RenderOptions, provenance


def disk_page(dpi: float = 300.0, radius: float = 10.0) -> bytes:
    """A sphere-cap disk report through the demo calibration."""
    from importlib import resources

    from maskgen import disk
    from maskgen.calibration import loads
    from maskgen.render.grey import GreyOptions, render_disk
    from maskgen.report.design import disk_html

    raw = resources.files("maskgen").joinpath("data/demo_calibration.json").read_bytes()
    calibration = loads(raw, "demo")
    lam_lo, lam_hi = calibration.lambda_range
    design = disk.design(disk.SphereCap(curvature_radius=7.0), radius, lam_min=lam_lo)
    options = GreyOptions(dpi=dpi)

    def lam_at(R):
        import numpy as np

        return np.clip(design.lambda_at(R), lam_lo, lam_hi)

    grey_map = render_disk(lam_at, design.radius, design.hole, calibration, options)
    prov = {"maskgen_version": "test", "command": "maskgen disk sphere (test)",
            "calibration": {"source": "demo", "sha256": "0" * 64}}
    return disk_html(design, grey_map, calibration, options, prov,
                     warnings=["a test warning for the disk"])


def relax_page() -> bytes:
    """A draft relaxation of a small cone (about 150 vertices)."""
    from maskgen.report.design import relax_html
    from maskgen.scenes import layout_scene, measure, run_preview

    layout = patterns.cone(lam_par=0.8, size=20.0)
    scene = layout_scene(layout, thickness=0.2, element_size=2.5)
    preview = run_preview(scene, tol=1e-6, max_iter=60)
    return relax_html(preview, measure(preview), name="cone", model="shell relaxation (test)",
                      command="maskgen relax cone (test)", parameters={"thickness_mm": 0.2})


@pytest.fixture(scope="session")
def pages() -> dict[str, bytes]:
    from maskgen.report.design import layout_html

    cone = patterns.cone(lam_par=0.8, size=20.0)
    return {
        "pattern": layout_html(cone, RenderOptions(), provenance(cone, command="maskgen cone (test)")),
        "disk": disk_page(),
        "relax": relax_page(),
    }
