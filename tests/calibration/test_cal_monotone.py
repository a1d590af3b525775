"""Calibration data judged against the physics: monotone within a noise no fit sets (issue 10)."""
from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from maskgen.calibration import (Calibration, MaterialData, ProjectorData, fit_material,
                                 fit_projector, loads, dumps)
from maskgen.calibration._fitting import group_replicates, local_noise
from maskgen.errors import CalibrationError

from tests.calibration.conftest import NOISE, make_material, make_projector

#: The issue's two non-monotone files (both were fitted and used without a word).
ZIGZAG_MATERIAL = MaterialData(np.array([0.0, 20, 40, 60, 80, 100]),
                               np.array([0.99, 0.6, 0.95, 0.5, 0.9, 0.5]), source="m.csv")
ZIGZAG_PROJECTOR = ProjectorData(np.array([0.0, 50, 100, 150, 255]),
                                 np.array([0.1, 20, 10, 60, 130]), source="p.csv")


def test_zigzag_material_is_refused():
    with pytest.raises(CalibrationError, match=r"^m\.csv: lambda_par scatters by .* the data do "
                                               r"not determine a monotone curve; .*--allow-non-monotone"):
        fit_material(ZIGZAG_MATERIAL)


def test_zigzag_projector_is_refused():
    with pytest.raises(CalibrationError, match=r"^p\.csv: intensity_mw_cm2 scatters by .* mW/cm2"):
        fit_projector(ZIGZAG_PROJECTOR)


def test_zigzag_with_replicates_is_refused_by_the_reversal_test():
    # replicates measure the noise (0.005), so the 0.35 rise is ~100 standard errors
    rng = np.random.default_rng(0)
    x = np.repeat(ZIGZAG_MATERIAL.intensity_mw_cm2, 3)
    y = np.repeat(ZIGZAG_MATERIAL.lambda_par, 3) + rng.normal(0, 0.005, x.size)
    with pytest.raises(CalibrationError, match="a reversal of .* combined standard errors"):
        fit_material(MaterialData(x, y))


def test_allowed_non_monotone_data_carry_their_warning_everywhere():
    m = fit_material(ZIGZAG_MATERIAL, allow_non_monotone=True)
    assert np.all(np.diff(m.pchip.knots_lambda_par) <= 0)  # still made monotone
    (warning,) = m.warnings
    assert warning.startswith("non-monotone calibration accepted with --allow-non-monotone: m.csv")
    assert "warning: non-monotone" in m.summary()
    p = fit_projector(ZIGZAG_PROJECTOR, allow_non_monotone=True)
    cal = Calibration(m, p)
    assert cal.warnings == (warning, p.warnings[0])
    back = loads(dumps(cal))  # stored in the file, read back
    assert back.warnings == cal.warnings
    d = json.loads(dumps(cal))
    assert d["material"]["warnings"] == [warning]
    # a monotone curve fitted with the flag carries nothing
    assert fit_material(make_material(), allow_non_monotone=True).warnings == ()


def test_files_without_stored_warnings_read_as_none():
    d = json.loads(dumps(Calibration(fit_material(make_material()))))
    del d["material"]["warnings"]
    assert loads(json.dumps(d)).warnings == ()
    d["material"]["warnings"] = "oops"
    with pytest.raises(Exception, match="warnings='oops' must be a list of text"):
        loads(json.dumps(d))


def test_dense_data_are_binned_not_chained():
    # 100,000 rows 0.0002 mW/cm2 apart: the 0.02 tolerance chained them into 1 bin
    intensity = np.arange(100_000) * 0.0002
    lam = 1 - 0.3 * intensity / (intensity + 5)
    m = fit_material(MaterialData(intensity, lam))
    assert m.bins.x.size == 1000 and np.all(m.bins.count == 100)
    assert np.all(np.diff(m.bins.x) > 0)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(x=st.lists(st.floats(0, 100, allow_nan=False), min_size=1, max_size=200),
       tol=st.floats(0, 5))
def test_no_bin_spans_more_than_the_tolerance(x, tol):
    x = np.array(x)
    order, bins = group_replicates(x, tol)
    xs = x[order]
    assert np.all(np.diff(xs) >= 0) and np.all(np.diff(bins) >= 0)
    for b in np.unique(bins):
        members = xs[bins == b]
        assert members.max() - members.min() <= tol * (1 + 1e-9)
    # equal values always share a bin; values further apart than tol never do
    same = xs[:, None] == xs[None, :]
    assert np.all(bins[:, None] == bins[None, :], where=same)
    far = np.abs(xs[:, None] - xs[None, :]) > tol * (1 + 1e-9)
    assert not np.any((bins[:, None] == bins[None, :]) & far)


def test_noise_without_replicates_is_not_inflated_by_one_reversing_reading():
    d = make_projector()
    bumped = d.intensity_mw_cm2.copy()
    bumped[20] = bumped[19] - 5.0
    x, y = d.grey, bumped
    assert local_noise(x, y, np.ones(x.size)) < 0.5  # robust: the dip moves three of 31 terms
    with pytest.raises(CalibrationError, match="falls from"):
        fit_projector(ProjectorData(x, y))


def test_monotone_singletons_are_accepted_with_an_honest_noise():
    for seed in range(20):
        m = fit_material(make_material(seed=seed, replicates=1,
                                       intensities=np.arange(0.0, 121.0, 5.0)))
        assert 0.4 * NOISE < m.bins.noise_std < 2 * NOISE


def test_many_bins_of_a_monotone_curve_are_not_refused_by_chance():
    # 10,000 rows at random intensities: 1,000 bins, whose largest chance reversal was 3.2
    # sigma; the threshold grows with the bins so noise crosses it as rarely as 3 sigma once
    rng = np.random.default_rng(0)
    intensity = rng.uniform(0, 20, 10_000)
    lam = 1 - 0.3 * intensity / (intensity + 5) + rng.normal(0, 0.002, intensity.size)
    m = fit_material(MaterialData(intensity, lam))
    assert m.bins.x.size > 900 and m.warnings == ()


def test_many_bins_still_catch_a_dip_and_a_drift():
    from maskgen.calibration._fitting import PAIRWISE_BINS, monotone_problem

    rng = np.random.default_rng(1)
    n = 4 * PAIRWISE_BINS  # compared within windows plus against the running maximum
    x = np.arange(n, dtype=float)
    y = x * 1e-3 + rng.normal(0, 1e-4, n)
    sem = np.full(n, 1e-4)
    kwargs = dict(increasing=True, n_sigma=3.0, quantity="q", x_label="grey")
    assert monotone_problem(x, y, sem, 1e-4, "replicates", **kwargs) is None
    dip = y.copy()
    dip[5000] -= 0.01
    assert "falls from" in monotone_problem(x, dip, sem, 1e-4, "replicates", **kwargs)
    # a slow fall no window sees (1e-7 a bin: 3.6 sigma across a 512-bin window, under the
    # 8,192-bin threshold of ~4.9) but 28 sigma from the top: caught against the running max
    smooth = np.where(x < 4000, x * 1e-3, 3.999 - (x - 3999) * 1e-7)
    problem = monotone_problem(x, smooth, np.full(n, 1e-5), 1e-5, "replicates", **kwargs)
    assert problem and "falls from 3.999 " in problem


def test_residuals_of_large_fits_are_recomputed_not_stored():
    import json

    from maskgen.calibration import store

    rng = np.random.default_rng(0)
    intensity = rng.uniform(0, 20, store.STORED_RESIDUALS_MAX + 1)
    lam = 1 - 0.3 * intensity / (intensity + 5) + rng.normal(0, 0.002, intensity.size)
    m = fit_material(MaterialData(intensity, lam))
    text = dumps(Calibration(m))
    d = json.loads(text)
    assert d["material"]["pchip"]["quality"]["residuals"] is None
    back = loads(text).material
    np.testing.assert_allclose(back.pchip.quality.residuals, m.pchip.quality.residuals, atol=1e-15)
    np.testing.assert_allclose(back.hill.quality.residuals, m.hill.quality.residuals, atol=1e-12)
    assert json.loads(dumps(loads(text))) == d
