"""Calibration plots are valid PNG images."""
import io
import struct

import pytest

from maskgen.calibration import Calibration, plot_calibration, plot_material, plot_projector

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == PNG_SIGNATURE
    assert data[12:16] == b"IHDR" and data[-8:-4] == b"IEND"
    return struct.unpack(">II", data[16:24])


@pytest.mark.parametrize("which", ["material", "projector", "both"])
def test_plots_are_png(material, projector, which):
    plots = {"material": lambda: plot_material(material),
             "projector": lambda: plot_projector(projector),
             "both": lambda: plot_calibration(Calibration(material, projector))}
    data = plots[which]()
    width, height = png_size(data)
    assert height > 300 and width >= height * (1.5 if which == "both" else 0.9)


def test_png_decodes(material):
    from PIL import Image

    image = Image.open(io.BytesIO(plot_material(material.with_model("hill"))))
    image.load()
    assert image.format == "PNG" and image.mode in ("RGB", "RGBA")
