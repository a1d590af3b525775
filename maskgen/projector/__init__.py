"""Projector frames: device profiles, camera registration, flat field, DMD bit-planes, sequences.

Stages, bottom up (each a small module):

* :mod:`~maskgen.projector.devices` -- device profiles (TOML) and their limits;
* :mod:`~maskgen.projector.pixels` -- the native mirror grid (orthogonal or diamond),
  the uniform projector plane and exact per-mirror coverage;
* :mod:`~maskgen.projector.geometry` -- homographies sample mm <-> projector px, RANSAC fit;
* :mod:`~maskgen.projector.checkerboard` / :mod:`~maskgen.projector.registration` --
  the checkerboard frame, corner detection, camera-based calibration and its JSON;
* :mod:`~maskgen.projector.flatfield` -- flat-field correction from a full-on photo;
* :mod:`~maskgen.projector.designs` / :mod:`~maskgen.projector.frames` -- a design in
  sample mm rendered into the native grid (warp, flat field, response, quantisation);
* :mod:`~maskgen.projector.bitplanes` -- bit-planes, exposure plans, 24-bit packing;
* :mod:`~maskgen.projector.sequence` / :mod:`~maskgen.projector.manifest` -- sequences
  of designs on one sheet, numbered frames and their manifest;
* :mod:`~maskgen.projector.preview` -- the frames drawn over the calibration photo.

>>> from maskgen.projector import ProjectorGrid
>>> ProjectorGrid(912, 1140, "diamond").plane_size   # a 16:10 field in column pitches
(912.5, 570.5)
"""
from maskgen.projector.bitplanes import (BIT_NAMES, ExposurePlan, Mode, bit_planes, from_bit_planes,
                                         pack_bits, pack_bytes, plan_exposure, unpack_bits,
                                         unpack_bytes)
from maskgen.projector.checkerboard import Checkerboard, PatternNotFoundError
from maskgen.projector.designs import ExposureDesign, from_layout, from_outline, from_radial_profile
from maskgen.projector.devices import Device, DeviceError, ExposureError, Packing, parse_device, read_device
from maskgen.projector.flatfield import FlatField, flat_correction, flat_from_native, flat_from_photo
from maskgen.projector.frames import Frame, FrameOptions, Quantiser, render_frame
from maskgen.projector.geometry import Homography, HomographyFit, fit_homography
from maskgen.projector.pixels import PixelLayout, ProjectorGrid
from maskgen.projector.registration import GeometryCalibration, calibrate_geometry, loads_geometry

__all__ = [
    "BIT_NAMES", "Checkerboard", "Device", "DeviceError", "ExposureDesign", "ExposureError",
    "ExposurePlan", "FlatField", "Frame", "FrameOptions", "GeometryCalibration", "Homography",
    "HomographyFit", "Mode", "Packing", "PatternNotFoundError", "PixelLayout", "ProjectorGrid",
    "Quantiser", "bit_planes", "calibrate_geometry", "fit_homography", "flat_correction",
    "flat_from_native", "flat_from_photo", "from_bit_planes", "from_layout", "from_outline",
    "from_radial_profile", "loads_geometry", "pack_bits", "pack_bytes", "parse_device",
    "plan_exposure", "read_device", "render_frame", "unpack_bits", "unpack_bytes",
]
