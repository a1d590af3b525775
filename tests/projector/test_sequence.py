import io
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from maskgen.calibration.response import LinearResponse
from maskgen.errors import DesignError, TemplateError
from maskgen.patterns import anticone, cone
from maskgen.projector.bitplanes import Mode, unpack_bits
from maskgen.projector.designs import from_layout
from maskgen.projector.devices import ExposureError
from maskgen.projector.geometry import Homography
from maskgen.projector.manifest import Manifest, pack_images, schedule
from maskgen.projector.sequence import (Setup, StepSpec, parse_sequence, prepare_step, read_sequence,
                                        resolve_mode)
from tests.projector.conftest import small_device

ROOT = Path(__file__).resolve().parents[2]


def test_shipped_sequence_parses():
    spec = read_sequence(ROOT / "templates/sequences/three-shapes.toml")
    assert len(spec.steps) == 3 and spec.device == "lcr4500"
    assert all(Path(s.design).exists() for s in spec.steps)
    assert spec.steps[1].reset_s == 5.0 and spec.steps[0].dose_mj_cm2 == 24000.0


@pytest.mark.parametrize("data,needle", [
    ({"device": "x", "steps": []}, "unknown key(s) steps"),
    ({"device": "x"}, "at least one [[step]]"),
    ({"step": [{"design": "a.toml", "exposure": 3}]}, "unknown key(s) exposure"),
    ({"step": [{"exposure_s": 3}]}, "needs design"),
    ({"step": [{"design": "a", "exposure_s": 3, "dose_mj_cm2": 4}]}, "not both"),
    ({"step": [{"design": "a", "exposure_s": -3}]}, "exposure_s=-3"),
    ({"step": [{"design": "a", "offset_mm": [1]}]}, "offset_mm=[1]"),
    ({"step": [{"design": "a"}, {"design": "b", "wait_s": "long"}]}, "step 2: wait_s='long'"),
])
def test_bad_sequences_refused(data, needle):
    with pytest.raises(TemplateError) as info:
        parse_sequence(data, "seq.toml")
    assert needle in str(info.value)


def _setup(mode="bitplanes", bits=8, **dev):
    device = small_device(200, 150, **dev)
    m, options = resolve_mode(device, mode, bits, None)
    return Setup(device, Homography(device.default_homography()), LinearResponse(100.0), None, m, options)


def _steps(setup):
    a = prepare_step(setup, StepSpec("a", 0, "cone", offset_mm=(-4, 0), exposure_s=30.0, wait_s=5.0),
                     from_layout(cone(lam_par=0.9, size=6)))
    b = prepare_step(setup, StepSpec("b", 1, "anti", offset_mm=(4, 0), dose_mj_cm2=1200.0,
                                     intensity_mw_cm2=50.0, reset_s=2.0),
                     from_layout(anticone(lam_par=0.9, size=6)))
    return [a, b]


def test_manifest_grows_consistently_frame_by_frame():
    setup = _setup()
    steps = _steps(setup)
    assert steps[1].plan.requested_us == 24_000_000  # 1200 mJ/cm2 at 50 mW/cm2 = 24 s
    blocks = schedule(steps, setup)
    assert [b.kind for b in blocks] == ["exposure", "wait", "exposure", "reset"]
    manifest = Manifest({"test": True}, steps, blocks, setup)
    files = {}
    for record, placed in pack_images(blocks, setup, version="t"):
        files[record.file] = record.data
        manifest.add(record)
        body = manifest.to_dict()
        assert body["complete"] is False
        for frame in body["frames"]:
            assert frame["file"] in files
        for block in body["schedule"]:
            for p in block["patterns"]:
                assert p["frame"] in files and p["sha256"] == next(
                    f["sha256"] for f in body["frames"] if f["file"] == p["frame"])
    manifest.complete = True
    body = manifest.to_dict()
    assert body["complete"] and len(body["schedule"]) == 4
    assert body["totals"]["dark_us"] == 5_000_000
    # 8 + 8 bit-planes + 1 full-on plane -> one 24-bit image (all-zero top planes are shared)
    assert len(body["frames"]) == 1 and body["frames"][0]["packing"] == "rgb24"
    rgb = np.asarray(Image.open(io.BytesIO(files["frame_0000.png"])))
    planes = unpack_bits(rgb)
    for block in body["schedule"][:1]:
        for p, want in zip(block["patterns"], steps[0].frame.levels[None] >> np.arange(8)[:, None, None] & 1):
            assert np.array_equal(planes[p["bit_position"]], want.astype(bool))
    json.dumps(body)  # strict JSON


def test_interrupted_run_lists_only_written_frames():
    setup = _setup(mode="dither", bits=1)
    steps = _steps(setup)
    blocks = schedule(steps, setup)
    manifest = Manifest({}, steps, blocks, setup)
    gen = pack_images(blocks, setup)
    record, _ = next(gen)
    manifest.add(record)
    body = manifest.to_dict()  # the run stops here
    assert not body["complete"] and "totals" not in body
    listed = {p["frame"] for b in body["schedule"] for p in b["patterns"]}
    assert listed <= {f["file"] for f in body["frames"]}


def test_grey_packing_three_per_image_and_video_frames():
    setup = _setup(mode="grey", bits=8)
    steps = _steps(setup)
    images = [r for r, _ in pack_images(schedule(steps, setup), setup) if r]
    assert [r.patterns for r in images] == [3] and images[0].packing == "rgb24"
    dev = small_device(200, 150, packing="grey", bits=[8])
    m, options = resolve_mode(dev, None, None, None)
    vs = Setup(dev, Homography(dev.default_homography()), LinearResponse(100.0), None, m, options)
    records = [r for r, _ in pack_images(schedule(_steps(vs), vs), vs) if r]
    assert m is Mode.GREY and all(r.packing == "grey8" for r in records) and len(records) == 3


def test_modes_the_device_cannot_show():
    dev = small_device(packing="grey", bits=[8])
    with pytest.raises(ExposureError, match="grey video frames"):
        resolve_mode(dev, "bitplanes", None, None)
    with pytest.raises(ExposureError, match="not a bit depth"):
        resolve_mode(small_device(bits=[1, 8]), "bitplanes", 4, None)
    with pytest.raises(ExposureError, match="needs mode 'bitplanes'"):
        resolve_mode(small_device(), "grey", 6, None)


def test_step_errors_name_the_step():
    setup = _setup()
    with pytest.raises(DesignError, match="step 1 .*exposure_s"):
        prepare_step(setup, StepSpec("a", 0), from_layout(cone(lam_par=0.9, size=6)))
    rel = Setup(setup.device, setup.homography, LinearResponse(1.0), None, setup.mode, setup.options,
                units="relative")
    with pytest.raises(DesignError, match="needs intensities in mW/cm2"):
        prepare_step(rel, StepSpec("a", 0, dose_mj_cm2=5.0), from_layout(cone(lam_par=0.9, size=6)))
