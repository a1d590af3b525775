"""The demo datasets regenerate byte for byte and calibrate cleanly."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from maskgen.calibration import (Calibration, fit_material, fit_projector, read_material_csv,
                                 read_projector_csv)

DATA = Path(__file__).resolve().parents[2] / "templates" / "data"


@pytest.fixture(scope="module")
def make_demo():
    spec = importlib.util.spec_from_file_location("make_demo", DATA / "make_demo.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_demo_files_match_their_generator(make_demo):
    assert (DATA / "demo_material.csv").read_text() == make_demo.material_csv_text()
    assert (DATA / "demo_projector.csv").read_text() == make_demo.projector_csv_text()


def test_demo_material_calibrates_to_its_generating_curve(make_demo):
    data = read_material_csv(DATA / "demo_material.csv")
    assert data.exposure_s == 1200.0 and set(data.sample) == {"S1", "S2", "S3"}
    assert data.intensity_mw_cm2.min() == 0 and data.intensity_mw_cm2.max() == 120
    m = fit_material(data)
    truth = np.array([make_demo.DELTA, make_demo.I50_MW_CM2, make_demo.N])
    assert np.all(np.abs(m.hill.params - truth) < 3 * m.hill.stderr)
    assert 0.46 < m.lambda_range[0] < 0.50
    assert m.metadata.sample == "S1, S2, S3"


def test_demo_projector_calibrates_to_gamma_2_2(make_demo):
    p = fit_projector(read_projector_csv(DATA / "demo_projector.csv"))
    assert abs(p.gamma.gamma - make_demo.GAMMA) < 3 * p.gamma.stderr[1]
    assert 125 < p.intensity_range_mw_cm2[1] < 135
    m = fit_material(read_material_csv(DATA / "demo_material.csv"))
    c = Calibration(m, p)
    assert c.lambda_to_grey(np.linspace(*c.lambda_range, 50)).max_abs_lambda_error < 4e-3  # 8 bit over a 0.52 range


def test_shipped_demo_calibration_is_the_demo_data_fitted():
    """maskgen/data/demo_calibration.json (``--calibration demo``) matches the CSVs."""
    from importlib import resources

    from maskgen.calibration import loads

    shipped = loads(resources.files("maskgen").joinpath("data/demo_calibration.json").read_bytes())
    m = fit_material(read_material_csv(DATA / "demo_material.csv"))
    p = fit_projector(read_projector_csv(DATA / "demo_projector.csv"))
    np.testing.assert_allclose(shipped.lambda_range, Calibration(m, p).lambda_range, rtol=1e-12)
    lam = np.linspace(*shipped.lambda_range, 7)
    np.testing.assert_allclose(shipped.lambda_to_intensity(lam), Calibration(m, p).lambda_to_intensity(lam),
                               rtol=1e-10)
