"""Synthetic calibration data from known curves (fixed seeds)."""
from __future__ import annotations

import numpy as np
import pytest

from maskgen.calibration import MaterialData, ProjectorData, fit_material, fit_projector
from maskgen.calibration.hill import hill_lambda
from maskgen.calibration.gamma import gamma_intensity

#: The known material curve: delta, i50 (mW/cm2), n.
TRUE_HILL = (0.25, 45.0, 3.0)
NOISE = 0.005
#: The known projector: i_max (mW/cm2), gamma, g0, offset (mW/cm2).
TRUE_GAMMA = (100.0, 2.2, 0.0, 0.05)


def make_material(seed: int = 1, replicates: int = 3, noise: float = NOISE,
                  intensities=None) -> MaterialData:
    rng = np.random.default_rng(seed)
    levels = np.arange(0.0, 121.0, 10.0) if intensities is None else np.asarray(intensities, float)
    intensity = np.repeat(levels, replicates)
    lam = hill_lambda(intensity, *TRUE_HILL) + rng.normal(0.0, noise, intensity.size)
    return MaterialData(intensity, lam, source="synthetic")


def make_projector(seed: int = 2, step: int = 8) -> ProjectorData:
    rng = np.random.default_rng(seed)
    grey = np.r_[np.arange(0, 256, step), 255].astype(float)
    clean = gamma_intensity(grey, *TRUE_GAMMA, 255.0)
    measured = clean * (1 + rng.normal(0, 0.003, grey.size)) + rng.normal(0, 0.01, grey.size)
    return ProjectorData(grey, np.abs(measured), source="synthetic")


@pytest.fixture(scope="session")
def material_data() -> MaterialData:
    return make_material()


@pytest.fixture(scope="session")
def material(material_data):
    return fit_material(material_data, wavelength_nm=365.0, temperature_c=25.0, date="2024-05-03")


@pytest.fixture(scope="session")
def projector():
    return fit_projector(make_projector(), wavelength_nm=365.0)
