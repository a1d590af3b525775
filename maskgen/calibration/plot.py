"""Calibration plots: data with error bars, both fits, and a residuals panel, as PNG bytes.

Uses matplotlib's object API with the Agg canvas (no pyplot, no global state), so it
runs headless and in threads.
"""
from __future__ import annotations

import io

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from maskgen.calibration.chain import Calibration
from maskgen.calibration.material import MaterialCalibration, MaterialModel
from maskgen.calibration.projector import ProjectorCalibration, ProjectorModel

_DPI = 120


def _conditions(meta) -> str:
    parts = []
    if meta.wavelength_nm is not None:
        parts.append(f"{meta.wavelength_nm:g} nm")
    if meta.temperature_c is not None:
        parts.append(f"{meta.temperature_c:g} °C")
    if meta.exposure_s is not None:
        parts.append(f"{meta.exposure_s:g} s")
    parts += [x for x in (meta.sample, meta.date) if x]
    return ", ".join(parts)


def _draw(top, bottom, *, x, y, bins, curves, residuals, noise, xlabel, ylabel, title) -> None:
    """Data, bin means +- standard error, fitted curves; residuals of each curve below."""
    top.plot(x, y, ".", color="0.6", ms=4, label="data", zorder=1)
    top.errorbar(bins.x, bins.mean, yerr=bins.sem, fmt="o", color="k", ms=4, capsize=3,
                 label="binned mean ± s.e.", zorder=3)
    for (grid, values, label, style) in curves:
        top.plot(grid, values, style, lw=1.6, label=label, zorder=2)
    top.set_ylabel(ylabel)
    top.set_title(title, fontsize=9)
    top.legend(fontsize=7, loc="best")
    top.grid(alpha=0.3)
    bottom.axhspan(-noise, noise, color="0.9", label="± noise (1σ)")
    bottom.axhline(0.0, color="k", lw=0.8)
    for (res, label, style) in residuals:
        if np.all(np.isfinite(res)):
            bottom.plot(x, res, style, ms=4, label=label)
    bottom.set_xlabel(xlabel)
    bottom.set_ylabel("residual")
    bottom.legend(fontsize=7, loc="best")
    bottom.grid(alpha=0.3)


def _material_panels(top, bottom, m: MaterialCalibration) -> None:
    lo, hi = m.domain_mw_cm2
    grid = np.linspace(lo, hi, 400)
    h = m.hill
    used = {MaterialModel.PCHIP: "", MaterialModel.HILL: ""}
    used[m.model] = " [used]"
    curves = [(grid, m.pchip.lambda_par(grid), f"PCHIP, R²={m.pchip.quality.r_squared:.4f}"
               f"{used[MaterialModel.PCHIP]}", "-C0")]
    if h.success:
        curves.append((grid, h.lambda_par(grid),
                       f"Hill Δ={h.delta:.4g}±{h.stderr[0]:.2g}, "
                       f"I50={h.i50_mw_cm2:.4g}±{h.stderr[1]:.2g}, "
                       f"n={h.n:.3g}±{h.stderr[2]:.2g}, "
                       f"R²={h.quality.r_squared:.4f}{used[MaterialModel.HILL]}",
                       "--C3"))
    title = "material: λ∥ vs intensity"
    if _conditions(m.metadata):
        title += f" ({_conditions(m.metadata)})"
    _draw(top, bottom, x=m.data.intensity_mw_cm2, y=m.data.lambda_par, bins=m.bins, curves=curves,
          residuals=[(m.pchip.quality.residuals, "PCHIP", "oC0"),
                     (h.quality.residuals, "Hill", "xC3")],
          noise=m.bins.noise_std, xlabel="intensity (mW/cm²)", ylabel="λ∥", title=title)


def _projector_panels(top, bottom, p: ProjectorCalibration) -> None:
    grid = np.linspace(p.bins.x[0], p.bins.x[-1], 400)
    g = p.gamma
    used = {ProjectorModel.TABLE: "", ProjectorModel.GAMMA: ""}
    used[p.model] = " [used]"
    curves = [(grid, p.table.intensity(grid), f"table (PCHIP), R²={p.table.quality.r_squared:.5f}"
               f"{used[ProjectorModel.TABLE]}", "-C0")]
    if g.success:
        curves.append((grid, g.intensity(grid),
                       f"gamma γ={g.gamma:.4g}±{g.stderr[1]:.2g}, I_max={g.i_max_mw_cm2:.4g}, "
                       f"g0={g.g0:.2f}, offset={g.offset_mw_cm2:.3g}, R²={g.quality.r_squared:.5f}"
                       f"{used[ProjectorModel.GAMMA]}", "--C3"))
    title = f"projector: intensity vs {p.bits}-bit grey"
    if _conditions(p.metadata):
        title += f" ({_conditions(p.metadata)})"
    _draw(top, bottom, x=p.data.grey, y=p.data.intensity_mw_cm2, bins=p.bins, curves=curves,
          residuals=[(p.table.quality.residuals, "table", "oC0"),
                     (g.quality.residuals, "gamma", "xC3")],
          noise=p.bins.noise_std, xlabel=f"grey level ({p.bits} bit)", ylabel="intensity (mW/cm²)",
          title=title)


def _png(parts) -> bytes:
    fig = Figure(figsize=(6.4 * len(parts), 6.0), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, len(parts), squeeze=False, height_ratios=[3, 1.3], sharex="col")
    for column, (draw, calibration) in enumerate(parts):
        draw(axes[0, column], axes[1, column], calibration)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    return buffer.getvalue()


def plot_material(material: MaterialCalibration) -> bytes:
    """PNG bytes: material data, bin means ± s.e., PCHIP and Hill fits, residuals."""
    return _png([(_material_panels, material)])


def plot_projector(projector: ProjectorCalibration) -> bytes:
    """PNG bytes: projector readings, table and gamma fits, residuals."""
    return _png([(_projector_panels, projector)])


def plot_calibration(calibration: Calibration) -> bytes:
    """PNG bytes of every part of a calibration, side by side."""
    parts = []
    if calibration.material is not None:
        parts.append((_material_panels, calibration.material))
    if calibration.projector is not None:
        parts.append((_projector_panels, calibration.projector))
    return _png(parts)
