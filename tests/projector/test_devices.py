from pathlib import Path

import numpy as np
import pytest

from maskgen.projector.devices import DeviceError, ExposureError, Packing, parse_device, read_device
from maskgen.projector.pixels import PixelLayout
from tests.projector.conftest import small_device

ROOT = Path(__file__).resolve().parents[2]
PROFILES = sorted((ROOT / "templates" / "devices").glob("*.toml"))


def test_shipped_profiles_parse_and_comment_every_key():
    names = {p.stem for p in PROFILES}
    assert {"lcr4500", "lcr6500", "generic-1080p", "generic-4k", "vialux-xga"} <= names
    for path in PROFILES:
        dev = read_device(path)
        assert dev.sha256 and dev.source == str(path)
        for line in path.read_text().splitlines():
            if "=" in line and not line.lstrip().startswith("#"):
                assert "#" in line, f"{path.name}: key without a comment: {line}"


@pytest.mark.parametrize("name,size,layout,packing", [
    ("lcr4500", (912, 1140), PixelLayout.DIAMOND, Packing.RGB24),
    ("lcr6500", (1920, 1080), PixelLayout.ORTHOGONAL, Packing.RGB24),
    ("generic-1080p", (1920, 1080), PixelLayout.ORTHOGONAL, Packing.GREY),
    ("generic-4k", (3840, 2160), PixelLayout.ORTHOGONAL, Packing.GREY),
    ("vialux-xga", (1024, 768), PixelLayout.ORTHOGONAL, Packing.BIT1),
])
def test_profile_figures(name, size, layout, packing):
    dev = read_device(ROOT / "templates" / "devices" / f"{name}.toml")
    assert (dev.width_px, dev.height_px) == size
    assert dev.pixel_layout is layout and dev.packing is packing
    assert dev.min_exposure_us < dev.max_exposure_us


def test_vendor_profiles_cite_or_mark_every_figure():
    """Each figure of a DMD profile names its source [..] or says why it is unconfirmed."""
    for name in ("lcr4500", "lcr6500", "vialux-xga"):
        for line in (ROOT / "templates" / "devices" / f"{name}.toml").read_text().splitlines():
            key = line.split("=")[0].strip()
            if line.lstrip().startswith("#") or "=" not in line or key in ("name", "mm_per_px"):
                continue
            comment = line.split("#", 1)[1]
            assert "[" in comment or "(check:" in comment, f"{name}.toml: {key} has no source"


@pytest.mark.parametrize("name,per_bits", [
    ("lcr4500", (235, 700, 1570, 1700, 2000, 2500, 4500, 8333)),
    ("lcr6500", (105, 320, 420, 840, 1230, 1506, 2016, 4065)),
    ("vialux-xga", (44,) * 8),  # no table: every depth falls back to min_exposure_us
])
def test_minimum_exposure_per_bit_depth(name, per_bits):
    dev = read_device(ROOT / "templates" / "devices" / f"{name}.toml")
    assert tuple(dev.min_exposure_for_bits(b) for b in range(1, 9)) == per_bits
    assert dev.min_exposure_for_bits(1) == dev.min_exposure_us
    assert dev.describe()["min_exposure_us_by_bits"] == (None if name == "vialux-xga" else list(per_bits))


def test_minimum_exposure_of_a_depth_the_device_does_not_take():
    dev = read_device(ROOT / "templates" / "devices" / "generic-1080p.toml")
    assert dev.min_exposure_for_bits(8) == 16667
    with pytest.raises(ExposureError, match="bits=1 is not a bit depth"):
        dev.min_exposure_for_bits(1)


@pytest.mark.parametrize("table,needle", [
    ([10, 20, 30], "must be a list of 8 integers"),
    ([10, 20, 30, 40, 50, 60, 70, 80.5], "must be a list of 8 integers"),
    ("10", "must be a list of 8 integers"),
    ([10, 20, 30, 40, 50, 60, 70, True], "must be a list of 8 integers"),
    ([10, 20, 30, 40, 50, 60, 70, 2000], "entry for 8 bit(s) is 2000 us; must be in [10, 1000]"),
    ([5, 20, 30, 40, 50, 60, 70, 80], "entry for 1 bit(s) is 5 us"),
    ([12, 20, 30, 40, 50, 60, 70, 80], "the 1-bit entry must equal min_exposure_us"),
    ([10, 20, 30, 25, 50, 60, 70, 80], "4 bits 25 us < 3 bit(s) 30 us"),
])
def test_bad_minimum_exposure_tables_are_refused(table, needle):
    with pytest.raises(DeviceError) as info:
        parse_device(_data(min_exposure_us_by_bits=table), "dev.toml")
    assert needle in str(info.value) and "min_exposure_us_by_bits" in str(info.value)


def test_lcr4500_is_diamond_7_6_um():
    dev = read_device(ROOT / "templates" / "devices" / "lcr4500.toml")
    assert dev.pitch_um == 7.6 and dev.grid.diamond
    assert dev.grid.plane_size == (912.5, 570.5)  # 16:10 in column pitches


def _data(**changes):
    data = {"name": "x", "width_px": 64, "height_px": 48, "pixel_layout": "orthogonal",
            "pitch_um": 7.6, "bit_depths": [1, 8], "packing": "rgb24", "max_exposure_us": 1000,
            "min_exposure_us": 10, "frame_rate_hz": 60.0, "mm_per_px": 0.1}
    data.update(changes)
    return {k: v for k, v in data.items() if v is not None}


@pytest.mark.parametrize("changes,needle", [
    ({"colour": "blue"}, "unknown key(s) colour"),
    ({"width_px": None}, "missing width_px"),
    ({"homography": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}, "exactly one of mm_per_px"),
    ({"pixel_layout": "hexagonal"}, "pixel_layout='hexagonal'"),
    ({"bit_depths": [0, 9]}, "bit_depths"),
    ({"min_exposure_us": 5000}, "min_exposure_us=5000"),
    ({"mm_per_px": -1.0}, "mm_per_px=-1.0"),
    ({"width_px": 12.5}, "width_px=12.5"),
])
def test_bad_profiles_are_refused_naming_the_key(changes, needle):
    with pytest.raises(DeviceError, match=None) as info:
        parse_device(_data(**changes), "dev.toml")
    assert needle in str(info.value) and "dev.toml" in str(info.value)
    assert parse_device(_data(), "dev.toml").width_px == 64  # the change alone is refused


def test_unreadable_profiles(tmp_path):
    with pytest.raises(DeviceError, match="no such device profile"):
        read_device(tmp_path / "nope.toml")
    (tmp_path / "bad.toml").write_text("name = ")
    with pytest.raises(DeviceError, match="not valid TOML"):
        read_device(tmp_path / "bad.toml")


def test_default_homography_centres_the_sheet_y_up():
    dev = small_device(100, 80, mm_per_px=0.5)
    h = dev.default_homography()
    centre = h @ [0.0, 0.0, 1.0]
    up = h @ [0.0, 1.0, 1.0]
    assert np.allclose(centre[:2], [50, 40]) and np.allclose(up[:2], [50, 38])


def test_explicit_homography_is_normalised():
    m = [[20.0, 0.0, 64.0], [0.0, -20.0, 48.0], [0.0, 0.0, 2.0]]
    dev = parse_device(_data(mm_per_px=None, homography=m))
    assert np.allclose(dev.default_homography(), np.array(m) / 2)


def test_shipped_device_profiles_match_the_templates():
    """``maskgen/data/devices`` (used by a non-editable install) = ``templates/devices``."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    templates = {p.name: p.read_bytes() for p in (root / "templates/devices").glob("*.toml")}
    shipped = {p.name: p.read_bytes() for p in (root / "maskgen/data/devices").glob("*.toml")}
    assert templates and templates == shipped
