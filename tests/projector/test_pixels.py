import numpy as np
import pytest

from maskgen.projector.designs import from_layout
from maskgen.projector.frames import FrameOptions, render_frame
from maskgen.projector.geometry import Homography
from maskgen.errors import RenderError
from maskgen.projector.pixels import MAX_MIRRORS, ProjectorGrid
from maskgen.calibration.response import LinearResponse
from maskgen.layout import Layout
from maskgen.material import Material
from shapely.geometry import MultiPolygon, box
from tests.projector.conftest import small_device


@pytest.mark.parametrize("layout", ["orthogonal", "diamond"])
def test_lattice_is_a_bijection_onto_mirror_centres(layout):
    grid = ProjectorGrid(37, 51, layout)
    lj, li = grid._index
    assert len(set(zip(lj.ravel().tolist(), li.ravel().tolist()))) == 37 * 51
    centres = grid.lattice_to_plane(np.stack([li + 0.5, lj + 0.5], axis=-1))
    assert np.allclose(centres, grid.mirror_centres())
    xy = np.random.default_rng(0).uniform(0, 30, (100, 2))
    assert np.allclose(grid.lattice_to_plane(grid.plane_to_lattice(xy)), xy)


def test_diamond_mapping_as_documented():
    grid = ProjectorGrid(10, 10, "diamond")
    c = grid.mirror_centres()
    assert np.allclose(c[0, 0], [0.5, 0.5]) and np.allclose(c[1, 0], [1.0, 1.0])  # odd rows offset
    assert np.allclose(c[2, 0], [0.5, 1.5])  # row pitch is half the column pitch
    assert grid.mirror_area == 0.5


@pytest.mark.parametrize("layout", ["orthogonal", "diamond"])
def test_coverage_is_exact_area(layout):
    grid = ProjectorGrid(60, 90, layout)
    rng = np.random.default_rng(3)
    for _ in range(5):
        pts = rng.uniform(3, 40, (3, 2))
        ring = np.vstack([pts, pts[:1]])
        d1, d2 = pts[1] - pts[0], pts[2] - pts[0]
        area = abs(d1[0] * d2[1] - d1[1] * d2[0]) / 2
        cov = grid.coverage([ring], [1.0])
        assert cov.sum() * grid.mirror_area == pytest.approx(area, rel=1e-9)
        assert cov.min() >= 0 and cov.max() <= 1


def test_sample_reproduces_values_at_centres():
    grid = ProjectorGrid(30, 40, "diamond")
    values = np.random.default_rng(1).random(grid.shape)
    assert np.allclose(grid.sample(values, grid.mirror_centres()), values, atol=1e-6)


def _square_layout(side):
    sheet = box(-side / 2, -side / 2, side / 2, side / 2)
    return Layout("square", sheet, MultiPolygon([sheet]), Material(0.9, 0.5))


@pytest.mark.parametrize("layout", ["diamond", "orthogonal"])
@pytest.mark.parametrize("rotation_deg", [0.0, 30.0])
def test_a_square_stays_square(layout, rotation_deg):
    """Acceptance: a square in the sample plane is square on the sheet (aspect within 1 %).

    A square's second moments are equal about any pair of axes, at any rotation, so
    ``sqrt(var X / var Y)`` of the light over the mirror centres is its aspect ratio.
    """
    dev = small_device(200, 400 if layout == "diamond" else 200, layout, mm_per_px=0.1)
    grid = dev.grid
    design = from_layout(_square_layout(10.0)).placed((0.37, -0.21), rotation_deg)
    frame = render_frame(design, grid, Homography(dev.default_homography()), LinearResponse(1.0),
                         None, FrameOptions(bits=8))
    w = frame.delivered_mw_cm2
    xy = grid.mirror_centres()
    mean = (w[..., None] * xy).sum((0, 1)) / w.sum()
    var = (w[..., None] * (xy - mean) ** 2).sum((0, 1)) / w.sum()
    aspect = np.sqrt(var[0] / var[1])
    assert abs(aspect - 1) < 0.01
    assert np.sqrt(12 * var[0]) * 0.1 == pytest.approx(10.0, rel=0.01)  # side, mm
    if rotation_deg == 0:
        rows, cols = np.nonzero(frame.levels)
        span = (np.ptp(rows) + 1) / (np.ptp(cols) + 1)
        assert span == pytest.approx(2.0 if layout == "diamond" else 1.0, rel=0.02)


def test_grid_size_and_layout_refused_with_render_errors():
    with pytest.raises(RenderError, match=r"width_px=0 must be an integer in \[1, 20000\]"):
        ProjectorGrid(0, 10)
    with pytest.raises(RenderError, match=f"at most {MAX_MIRRORS}"):
        ProjectorGrid(20000, 20000)  # refused before the 400-million-mirror index is built
    with pytest.raises(RenderError, match="layout='hex' must be one of"):
        ProjectorGrid(10, 10, "hex")
