"""JSON report: content, areas, strict-JSON safety."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from maskgen.patterns import bistrip
from maskgen.render import RenderOptions, report_bytes, report_dict
from tests.render.conftest import provenance_for


def test_report_contents(layouts):
    layout = layouts["array_2x3"]
    report = report_dict(layout, outputs=["out/a.svg"], options=RenderOptions(mirror=True),
                         provenance=provenance_for(layout))
    assert report["pattern"] == "array" and report["parameters"]["nx"] == 2
    material = report["material"]
    assert material["theta_deg"] == pytest.approx(math.degrees(material["theta_rad"]))
    for key in ("gamma", "lambda_perp", "omega_rad", "omega_deg", "lambda_par", "nu"):
        assert key in material
    areas = report["areas"]
    assert areas["lit_mm2"] + areas["dark_mm2"] == pytest.approx(areas["sheet_mm2"])
    assert areas["lit_fraction"] == pytest.approx(layout.lit.area / layout.sheet.area)
    assert len(report["tips"]) == len(layout.tips) > 0
    assert set(report["tips"][0]) == {"x_mm", "y_mm", "angle_rad", "angle_deg", "sign", "kind"}
    assert report["interfaces"] == len(layout.interfaces())
    assert report["compatible"] is True and report["notes"] == []
    assert report["outputs"] == ["out/a.svg"]
    assert report["options"]["mirror"] is True and report["options"]["tone"] == "lit-clear"
    assert report["predictions"]["omega_rad"] == pytest.approx(layout.material.cone_deficit_rad)
    json.dumps(report, allow_nan=False)


def test_incompatible_layout_says_so(layouts):
    layout = layouts["bistrip_straight"]
    report = report_dict(layout, outputs=[], options=RenderOptions(), provenance={})
    assert report["compatible"] is False and "INCOMPATIBLE" in report["notes"][0]


def test_infinities_and_numpy_scalars_are_strict_json():
    layout = bistrip(lam_par=0.9, nu=0.0)  # theta = 90 deg, gamma = inf
    data = report_bytes(layout, outputs=[], options=RenderOptions(),
                        provenance={"seed": np.int64(3), "scale": np.float32(0.5), "t": (1, 2)})
    report = json.loads(data)
    assert report["material"]["gamma"] == "inf"
    assert report["provenance"] == {"seed": 3, "scale": 0.5, "t": [1, 2]}
    assert data.endswith(b"\n")
