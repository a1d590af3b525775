"""Generate the demo calibration datasets beside this script (seeded, reproducible).

    python templates/data/make_demo.py          # rewrites demo_material.csv, demo_projector.csv

``demo_material.csv``: lambda_par of three samples at 0-120 mW/cm² in 10 mW/cm² steps,
a sigmoidal (Hill) contraction from 1 to ~0.46 (a strongly actuating sheet, deep
enough for the paper's Fig. 5 designs), noise 0.005 (the paper's protocol:
20 min exposure).  ``demo_projector.csv``: an 8-bit projector with gamma 2.2, ~130
mW/cm² at full scale (above the material's calibrated 120), a small black level, 0.5 % + 0.02 mW/cm² meter noise.
The numbers are synthetic; the tests check that they regenerate byte for byte.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

SEED = 20240503
#: The curve behind demo_material.csv: lambda_par = 1 - DELTA I^N / (I50^N + I^N).
DELTA, I50_MW_CM2, N = 0.55, 45.0, 3.0
LAMBDA_NOISE = 0.005
EXPOSURE_S = 1200.0
#: The response behind demo_projector.csv: I = I_MAX (g/255)^GAMMA + OFFSET.
I_MAX_MW_CM2, GAMMA, OFFSET_MW_CM2 = 130.0, 2.2, 0.05


def material_csv_text(seed: int = SEED) -> str:
    rng = np.random.default_rng(seed)
    intensity = np.arange(0.0, 121.0, 10.0)
    lines = ["# maskgen demo material calibration (synthetic; templates/data/make_demo.py)",
             f"# Hill curve delta={DELTA} i50={I50_MW_CM2} mW/cm2 n={N}, noise {LAMBDA_NOISE}",
             "intensity_mw_cm2,lambda_par,exposure_s,sample"]
    for sample in ("S1", "S2", "S3"):
        s = intensity**N / (I50_MW_CM2**N + intensity**N)
        lam = 1.0 - DELTA * s + rng.normal(0.0, LAMBDA_NOISE, intensity.size)
        lines += [f"{i:g},{v:.4f},{EXPOSURE_S:g},{sample}" for i, v in zip(intensity, lam)]
    return "\n".join(lines) + "\n"


def projector_csv_text(seed: int = SEED) -> str:
    rng = np.random.default_rng(seed + 1)
    grey = np.r_[np.arange(0, 256, 15), 255]
    clean = I_MAX_MW_CM2 * (grey / 255.0) ** GAMMA + OFFSET_MW_CM2
    measured = np.abs(clean * (1 + rng.normal(0, 0.005, grey.size)) + rng.normal(0, 0.02, grey.size))
    lines = ["# maskgen demo projector response (synthetic; templates/data/make_demo.py)",
             f"# gamma {GAMMA}, {I_MAX_MW_CM2:g} mW/cm2 at full scale, black level {OFFSET_MW_CM2}",
             "grey,intensity_mw_cm2"]
    lines += [f"{g:d},{v:.3f}" for g, v in zip(grey, measured)]
    return "\n".join(lines) + "\n"


def main() -> None:
    from maskgen.fileio import atomic_write

    here = Path(__file__).resolve().parent
    atomic_write(here / "demo_material.csv", material_csv_text().encode(), force=True)
    atomic_write(here / "demo_projector.csv", projector_csv_text().encode(), force=True)


if __name__ == "__main__":
    main()
