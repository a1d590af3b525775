"""The package face: provenance, render_bytes / read_layout / read_interface_paths."""
from __future__ import annotations

from datetime import datetime

import ezdxf
import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from maskgen.errors import FileFormatError, RenderError
from maskgen.fileio import atomic_write
from maskgen.render import (OutputFormat, RenderOptions, provenance, read_interface_paths,
                            read_layout, render_bytes)
from tests.render.conftest import assert_same_geometry, ellipse


def test_provenance(layouts):
    from maskgen import __version__

    layout = layouts["cone"]
    record = provenance(layout, command="maskgen cone", pattern="overridden")
    assert record["maskgen_version"] == __version__
    assert datetime.fromisoformat(record["created_utc"]).utcoffset().total_seconds() == 0
    assert record["command"] == "maskgen cone" and record["pattern"] == "overridden"
    assert record["material"]["lambda_par"] == 0.9


@pytest.mark.parametrize("fmt,magic", [(OutputFormat.SVG, b"<?xml"), (OutputFormat.PNG, b"\x89PNG"),
                                       (OutputFormat.DXF, b"  0\nSECTION"),
                                       (OutputFormat.GDS, b"\x00\x06\x00\x02")])
def test_render_bytes_dispatch(layouts, fmt, magic):
    options = RenderOptions(dpi=100.0, label=False)
    assert render_bytes(layouts["cone"], fmt, options, {}).startswith(magic)
    assert render_bytes(layouts["cone"], fmt.value, options, {}).startswith(magic)


def test_read_layout_refuses_png_and_unknown(layouts, tmp_path):
    path = atomic_write(tmp_path / "m.png", render_bytes(layouts["cone"], OutputFormat.PNG,
                                                         RenderOptions(dpi=50.0), {}))
    with pytest.raises(FileFormatError, match="raster"):
        read_layout(path)
    with pytest.raises(RenderError, match="'.pdf'"):
        read_layout(tmp_path / "m.pdf")


@pytest.mark.parametrize("fmt", [OutputFormat.SVG, OutputFormat.DXF])
def test_interface_paths_from_a_maskgen_file(layouts, tmp_path, fmt):
    layout = layouts["snap_ellipse"]
    path = atomic_write(tmp_path / f"m.{fmt.value}",
                        render_bytes(layout, fmt, RenderOptions(mirror=True, label=False), {}))
    rings = [p for p in read_interface_paths(path) if layout.sheet.contains(Point(p[0]))]
    (ring,) = rings
    assert np.array_equal(ring[0], ring[-1])
    assert_same_geometry(Polygon(ring), layout.lit.geoms[0])


def hand_drawn_ellipse(tmp_path, fmt: OutputFormat):
    """An 8 x 5 mm (semi-axes) ellipse centred at (20, 15) mm, y up, as a user draws it."""
    path = tmp_path / f"curve.{fmt.value}"
    if fmt is OutputFormat.SVG:
        path.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="40mm" height="30mm" '
                        'viewBox="0 0 400 300"><ellipse cx="200" cy="150" rx="80" ry="50"/></svg>')
    else:
        doc = ezdxf.new("R2000")
        doc.header["$INSUNITS"] = 4
        doc.modelspace().add_ellipse((20, 15), major_axis=(8, 0), ratio=5 / 8)
        doc.saveas(path)
    return path


@pytest.mark.parametrize("fmt", [OutputFormat.SVG, OutputFormat.DXF])
def test_interface_paths_feed_snap(tmp_path, fmt):
    from maskgen.patterns import snap

    (curve,) = read_interface_paths(hand_drawn_ellipse(tmp_path, fmt), tolerance_mm=1e-3)
    t = np.arctan2((curve[:, 1] - 15) / 5, (curve[:, 0] - 20) / 8)
    np.testing.assert_allclose(curve, np.column_stack([20 + 8 * np.cos(t), 15 + 5 * np.sin(t)]),
                               atol=1e-9)
    assert np.array_equal(curve[0], curve[-1])
    layout = snap(curve, lam_par=0.9, tooth=1.0)
    assert layout.predictions["max_deviation_mm"] < 1.0
    assert layout.lit.area == pytest.approx(np.pi * 8 * 5, rel=0.05)


def test_interface_paths_refuse_gds(tmp_path):
    with pytest.raises(FileFormatError, match=".svg or .dxf"):
        read_interface_paths(tmp_path / "a.gds")


def test_ellipse_helper_is_closed():
    points = ellipse()
    assert np.array_equal(points[0], points[-1])
