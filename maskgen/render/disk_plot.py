"""The design plot of a grey-scale disk, like the seed paper's Fig. 5 top row."""
from __future__ import annotations

import io

import numpy as np


def disk_plot_png(design, shape, grey_map, calibration) -> bytes:
    """Three panels: lambda_par(R) and intensity(R); the map; target vs predicted profile."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(13, 4.2))
    R = np.linspace(design.hole, design.radius, 400)
    lam = np.clip(design.lambda_at(R), *calibration.lambda_range)
    ax1.plot(R, lam, color="C0")
    ax1.set_xlabel("reference radius R (mm)")
    ax1.set_ylabel("λ∥", color="C0")
    ax1.set_title(f"actuation: {design.kind}")
    ax1b = ax1.twinx()
    ax1b.plot(R, calibration.lambda_to_intensity(lam), color="C3", ls="--")
    ax1b.set_ylabel("intensity (mW/cm²)", color="C3")
    px = grey_map.pixels
    half = px.shape[0] * grey_map.pixel_mm / 2
    ax2.imshow(px, cmap="gray", extent=(-half, half, -half, half), interpolation="nearest",
               vmin=0, vmax=1 if px.dtype == bool else np.iinfo(px.dtype).max)
    ax2.set_title("illumination (grey level)")
    ax2.set_xlabel("x (mm)")
    ax2.set_ylabel("y (mm)")
    z0 = design.z_mm
    ax3.plot(design.psi_mm, z0.max() - z0, "k-", label="target")
    ok = np.isfinite(shape.z_mm)
    step = max(1, int(ok.sum()) // 30)
    ax3.plot(shape.psi_mm[ok][::step], (z0.max() - shape.z_mm[ok])[::step], "o", ms=4, color="C3",
             label="predicted (forward)")
    ax3.set_aspect("equal", adjustable="datalim")
    ax3.set_xlabel("distance from axis ψ (mm)")
    ax3.set_ylabel("height (mm)")
    ax3.set_title("profile")
    ax3.legend(loc="best", fontsize=8)
    fig.tight_layout()
    out = io.BytesIO()
    fig.savefig(out, format="png", dpi=110)
    plt.close(fig)
    return out.getvalue()
