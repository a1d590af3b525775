"""Render options: enums, validation messages naming value and range, raster guard."""
from __future__ import annotations

import dataclasses

import pytest

from maskgen.errors import RenderError
from maskgen.render.options import OutputFormat, PngMode, RasterGrid, RenderOptions, Tone


def test_defaults():
    options = RenderOptions()
    assert options.tone is Tone.LIT_CLEAR and options.png_mode is PngMode.GREY
    assert options.dpi == 2400.0 and options.margin_mm == 5.0 and options.mirror is False
    assert options.pixel_mm == pytest.approx(25.4 / 2400)


def test_text_values_become_enums():
    options = RenderOptions(tone="lit-opaque", png_mode="1bit")
    assert options.tone is Tone.LIT_OPAQUE and options.png_mode is PngMode.BILEVEL
    assert Tone.LIT_CLEAR.statement == "lit = clear"
    assert Tone.LIT_OPAQUE.statement == "lit = opaque"


def test_frozen_and_replace():
    options = RenderOptions()
    with pytest.raises(dataclasses.FrozenInstanceError):
        options.dpi = 300.0
    assert dataclasses.replace(options, dpi=300).dpi == 300.0


@pytest.mark.parametrize("kwargs,fragments", [
    ({"dpi": 5}, ["dpi=5", "[10, 100000]"]),
    ({"dpi": 2e5}, ["dpi=200000", "[10, 100000]"]),
    ({"dpi": float("nan")}, ["dpi=nan"]),
    ({"dpi": "300"}, ["dpi='300'"]),
    ({"margin_mm": -1.0}, ["margin_mm=-1.0", "[1, 1000] mm"]),
    ({"margin_mm": 0.0}, ["margin_mm=0.0", "[1, 1000] mm"]),
    ({"margin_mm": 5000}, ["margin_mm=5000"]),
    ({"tone": "negative"}, ["tone='negative'", "'lit-clear'", "'lit-opaque'"]),
    ({"png_mode": "rgb"}, ["png_mode='rgb'", "'grey'", "'1bit'"]),
    ({"mirror": "yes"}, ["mirror='yes'", "True or False"]),
    ({"label": 1}, ["label=1"]),
])
def test_bad_options_name_value_and_range(kwargs, fragments):
    with pytest.raises(RenderError) as info:
        RenderOptions(**kwargs)
    message = str(info.value)
    assert "\n" not in message
    for fragment in fragments:
        assert fragment in message
    with pytest.raises(RenderError):  # dataclasses.replace validates too
        dataclasses.replace(RenderOptions(), **kwargs)


@pytest.mark.parametrize("name,fmt", [("a.svg", "svg"), ("B.PNG", "png"), ("c.dxf", "dxf"),
                                      ("d.gds", "gds"), ("e.gds2", "gds"), ("f.GDSII", "gds")])
def test_format_from_extension(name, fmt):
    assert OutputFormat.from_path(name) is OutputFormat(fmt)


@pytest.mark.parametrize("name", ["mask.pdf", "mask", "mask.svg.bak"])
def test_unknown_extension_names_it_and_the_allowed_ones(name):
    with pytest.raises(RenderError) as info:
        OutputFormat.from_path(name)
    message = str(info.value)
    assert ".svg .png .dxf .gds .gds2 .gdsii" in message
    assert name in message


def test_raster_guard_gives_pixel_count_and_a_lower_dpi():
    with pytest.raises(RenderError) as info:
        RasterGrid.for_page(60.0, 60.0, 10_000.0)  # 23623 px square = 558 Mpx
    message = str(info.value)
    assert "558 Mpx" in message and "23623 x 23623" in message and "--dpi" in message
    suggested = float(message.split("--dpi ")[1].split()[0])
    RasterGrid.for_page(60.0, 60.0, suggested)  # the suggestion fits


def test_raster_grid_covers_the_page():
    grid = RasterGrid.for_page(30.0, 20.0, 254.0)
    assert (grid.width_px, grid.height_px) == (300, 200)
    grid = RasterGrid.for_page(30.05, 20.0, 254.0)
    assert grid.width_px == 301
