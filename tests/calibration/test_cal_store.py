"""Calibration JSON: exact round trips, merging parts, atomic and safe writes."""
import json

import numpy as np
import pytest

from maskgen.calibration import (Calibration, from_json_dict, read_calibration, to_json_dict,
                                 update_calibration, write_calibration)
from maskgen.calibration import store
from maskgen.errors import FileFormatError, MaskgenError, OutputExistsError


@pytest.fixture(params=["material", "projector", "both", "hill+gamma"])
def calibration(request, material, projector):
    return {"material": Calibration(material), "projector": Calibration(projector=projector),
            "both": Calibration(material, projector),
            "hill+gamma": Calibration(material.with_model("hill"), projector.with_model("gamma")),
            }[request.param]


def test_round_trip_is_exact(calibration, tmp_path):
    d = to_json_dict(calibration)
    assert to_json_dict(from_json_dict(d)) == d
    path = write_calibration(tmp_path / "cal.json", calibration)
    back = read_calibration(path)
    assert to_json_dict(back) == d
    assert path.read_bytes() == store.dumps(back)
    if calibration.material is not None:
        m, n = calibration.material, back.material
        lam = np.linspace(*m.lambda_range, 101)
        np.testing.assert_array_equal(n.intensity(lam), m.intensity(lam))
        np.testing.assert_array_equal(n.hill.covariance, m.hill.covariance)
        assert n.model is m.model and n.metadata == m.metadata


def test_file_contents(material, projector, tmp_path):
    path = write_calibration(tmp_path / "cal.json", Calibration(material, projector))
    d = json.loads(path.read_text())
    assert d["schema"] == "maskgen-calibration" and d["schema_version"] == 1
    assert "maskgen_version" in d
    m = d["material"]
    assert m["units"]["intensity"] == "mW/cm2"
    assert m["domain_mw_cm2"] == [0.0, 120.0]
    assert m["metadata"]["wavelength_nm"] == 365.0 and m["metadata"]["date"] == "2024-05-03"
    assert set(m["hill"]["stderr"]) == {"delta", "i50_mw_cm2", "n"}
    assert m["hill"]["quality"]["r_squared"] > 0.99
    assert len(m["pchip"]["knots_mw_cm2"]) == 13
    assert m["bins"]["count"] == [3] * 13
    assert d["projector"]["bits"] == 8 and "gamma" in d["projector"]["gamma"]


def test_update_adds_a_part_and_keeps_the_other(material, projector, tmp_path):
    path = tmp_path / "cal.json"
    update_calibration(path, projector=projector)
    merged = update_calibration(path, material=material)
    assert merged.material is not None and merged.projector is not None
    back = read_calibration(path)
    assert to_json_dict(back) == to_json_dict(Calibration(material, projector))
    with pytest.raises(OutputExistsError, match=r"already holds a material calibration; pass --force"):
        update_calibration(path, material=material.with_model("hill"))
    update_calibration(path, material=material.with_model("hill"), force=True)
    back = read_calibration(path)
    assert back.material.model.value == "hill" and back.projector is not None


def test_update_adds_a_projector_to_a_material_file(material, projector, tmp_path):
    path = tmp_path / "cal.json"
    update_calibration(path, material=material)
    before = to_json_dict(read_calibration(path))["material"]
    update_calibration(path, projector=projector)
    after = to_json_dict(read_calibration(path))
    assert after["material"] == before and after["projector"] is not None


def test_writing_never_overwrites_without_force(material, tmp_path):
    path = tmp_path / "cal.json"
    write_calibration(path, Calibration(material))
    with pytest.raises(OutputExistsError):
        write_calibration(path, Calibration(material))
    write_calibration(path, Calibration(material), force=True)
    assert [p.name for p in tmp_path.iterdir()] == ["cal.json"]  # no temporary files left


@pytest.mark.parametrize("content, message", [
    (b"{not json", r"^bad\.json: not valid JSON"),
    (b'{"schema": "other"}', r"not a maskgen calibration file"),
    (b'{"schema": "maskgen-calibration", "schema_version": 9}', r"schema_version=9; this maskgen reads 1"),
    (b'{"schema": "maskgen-calibration", "schema_version": 1, "material": {"model": "pchip"}}',
     r"malformed calibration \(KeyError"),
])
def test_bad_files_are_refused(tmp_path, material, content, message):
    path = tmp_path / "bad.json"
    path.write_bytes(content)
    with pytest.raises(FileFormatError, match=message):
        read_calibration(path)
    with pytest.raises(FileFormatError, match=message):
        update_calibration(path, material=material)
    update_calibration(path, material=material, force=True)  # replaces what was not a calibration
    assert read_calibration(path).material is not None


def test_update_needs_a_part(tmp_path):
    with pytest.raises(MaskgenError, match=r"needs a material or a projector part"):
        update_calibration(tmp_path / "cal.json")


def test_edited_inconsistent_knots_are_refused(material):
    d = to_json_dict(Calibration(material))
    d["material"]["pchip"]["knots_lambda_par"][5] = 2.0
    with pytest.raises(MaskgenError, match=r"non-increasing"):
        from_json_dict(d)
