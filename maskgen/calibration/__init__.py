"""Calibration: measured, monotone, exactly invertible curves from lab data.

lambda_par --material--> intensity (mW/cm²) --projector--> grey level
(docs/physics.md §6).  Typical use, as ``maskgen calibrate`` does it::

    from maskgen.calibration import (fit_material, fit_projector, read_material_csv,
                                     read_projector_csv, update_calibration, plot_calibration)

    material = fit_material(read_material_csv("data.csv"), wavelength_nm=365)
    calibration = update_calibration("cal.json", material=material)
    png = plot_calibration(calibration)

    calibration = read_calibration("cal.json")
    levels = calibration.lambda_to_grey([0.8, 0.9], bits=8)   # GreyLevels
"""
from maskgen.calibration.chain import Calibration, GreyLevels
from maskgen.calibration.csvdata import (MaterialData, ProjectorData, parse_material_csv,
                                         parse_projector_csv, read_material_csv, read_projector_csv)
from maskgen.calibration.hill import HillFit, hill_lambda
from maskgen.calibration.material import (MaterialCalibration, MaterialModel, PchipCurve,
                                          fit_material)
from maskgen.calibration.metadata import CalibrationMetadata
from maskgen.calibration.gamma import GammaFit, gamma_intensity
from maskgen.calibration.projector import (ProjectorCalibration, ProjectorModel, ProjectorTable,
                                           fit_projector)
from maskgen.calibration.response import LinearResponse, ProjectorResponse
from maskgen.calibration.store import (dumps, from_json_dict, loads, read_calibration, to_json_dict,
                                       update_calibration, write_calibration)

_PLOTS = ("plot_calibration", "plot_material", "plot_projector")


def __getattr__(name: str):
    # The plots pull in matplotlib; import it only when a plot is asked for.
    if name in _PLOTS:
        from maskgen.calibration import plot
        return getattr(plot, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "Calibration", "CalibrationMetadata", "GammaFit", "GreyLevels", "HillFit", "LinearResponse",
    "MaterialCalibration", "MaterialData", "MaterialModel", "PchipCurve", "ProjectorCalibration",
    "ProjectorData", "ProjectorModel", "ProjectorResponse", "ProjectorTable", "dumps",
    "fit_material", "fit_projector", "from_json_dict", "gamma_intensity", "hill_lambda", "loads",
    "parse_material_csv", "parse_projector_csv", "plot_calibration", "plot_material",
    "plot_projector", "read_calibration", "read_material_csv", "read_projector_csv",
    "to_json_dict", "update_calibration", "write_calibration",
]
