"""Shared layouts and the geometry comparison every round-trip test uses."""
from __future__ import annotations

import numpy as np
import pytest
import shapely

from maskgen.patterns import anticone, array, bistrip, cone, snap

#: 1 um: what the issue's acceptance list asks of every vector read-back.
TOLERANCE_MM = 1e-3


def ellipse(n: int = 64, a: float = 8.0, b: float = 5.0) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, n)
    points = np.column_stack([a * np.cos(t), b * np.sin(t)])
    points[-1] = points[0]
    return points


LAYOUT_BUILDERS = {
    "cone": lambda: cone(lam_par=0.9, size=20.0),
    "anticone": lambda: anticone(lam_par=0.8, nu=0.5, size=16.0),
    "array_2x3": lambda: array(lam_par=0.9, width=30.0, height=24.0, nx=2, ny=3),
    "bistrip_zigzag": lambda: bistrip(lam_par=0.9, teeth=4),
    "bistrip_straight": lambda: bistrip(lam_par=0.9, join="straight"),
    "snap_ellipse": lambda: snap(ellipse(), lam_par=0.9, tooth=1.0),
    "snap_ellipse_outside": lambda: snap(ellipse(), lam_par=0.9, tooth=1.0, lit_side="outside"),
}


@pytest.fixture(scope="session")
def layouts():
    return {name: build() for name, build in LAYOUT_BUILDERS.items()}


@pytest.fixture(params=sorted(LAYOUT_BUILDERS))
def layout(request, layouts):
    return layouts[request.param]


def geometry_error(a, b) -> tuple[float, float]:
    """(symmetric-difference area mm^2, Hausdorff distance mm) between two regions."""
    if a.is_empty and b.is_empty:
        return 0.0, 0.0
    return float(a.symmetric_difference(b).area), float(shapely.hausdorff_distance(a, b))


def assert_same_geometry(read, expected, tol: float = TOLERANCE_MM) -> None:
    """Read-back geometry within ``tol`` mm: Hausdorff < tol, area of the difference
    below a ``tol``-wide band along the boundary."""
    area, hausdorff = geometry_error(read, expected)
    assert hausdorff < tol, f"Hausdorff distance {hausdorff:.3g} mm >= {tol:g} mm"
    band = tol * max(expected.length, 1e-12)
    assert area < band, f"symmetric difference {area:.3g} mm^2 >= {band:.3g} mm^2"


def provenance_for(layout) -> dict:
    from maskgen.render import provenance

    return provenance(layout, command="pytest")


def write_read(layout, fmt, options, tmp_path):
    """Render to a file (atomically, as the CLI will) and read it back by extension."""
    from maskgen.fileio import atomic_write
    from maskgen.render import read_layout, render_bytes

    path = tmp_path / f"{layout.name}.{fmt.value}"
    atomic_write(path, render_bytes(layout, fmt, options, provenance_for(layout)), force=True)
    return read_layout(path)
