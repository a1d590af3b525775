import io
import json

import numpy as np
from PIL import Image

from maskgen.calibration.response import LinearResponse
from maskgen.patterns import cone
from maskgen.projector.designs import from_layout
from maskgen.projector.frames import FrameOptions, render_frame
from maskgen.projector.geometry import Homography, apply_homography
from maskgen.projector.preview import COLOURS, preview_png
from tests.projector.conftest import CAMERA_SIZE, setup


def test_preview_overlays_the_design_where_the_camera_sees_it():
    dev, grid, mm_to_px, mm_to_cam = setup()
    h = Homography(mm_to_px)
    design = from_layout(cone(lam_par=0.9, size=12.0)).placed((2.0, 1.0))
    frame = render_frame(design, grid, h, LinearResponse(1.0), None, FrameOptions())
    photo = np.full(CAMERA_SIZE[::-1], 60, np.uint8)
    blob = preview_png(photo, [(design, frame)], grid, h, mm_to_cam)
    image = Image.open(io.BytesIO(blob))
    assert image.size == CAMERA_SIZE and image.mode == "RGB"
    assert json.loads(image.info["maskgen"])["preview"] == [design.name]
    rgb = np.asarray(image).astype(int)
    inside = apply_homography(mm_to_cam, np.array([[2.0, 1.0 + 4.0]]))[0]   # in a lit wedge
    outside = apply_homography(mm_to_cam, np.array([[2.0 + 4.0, 1.0]]))[0]  # in a dark wedge
    pick = lambda p: rgb[int(p[1]), int(p[0])]  # noqa: E731
    lit, dark = pick(inside), pick(outside)
    assert lit[0] > 150 and lit[2] > 100 and abs(lit[0] - COLOURS[0][0] * 0.6 - 60 * 0.4) < 10
    assert np.all(np.abs(dark - 60) < 2)
