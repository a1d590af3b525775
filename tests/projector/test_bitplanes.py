import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from maskgen.projector.bitplanes import (BIT_NAMES, Mode, bit_planes, from_bit_planes,
                                         level_on_time_us, pack_bits, pack_bytes, plan_exposure,
                                         plane_exposures_us, unpack_bits, unpack_bytes)
from maskgen.errors import RenderError
from maskgen.projector.bitplanes import MAX_EXPOSURE_US
from maskgen.projector.devices import ExposureError
from tests.projector.conftest import small_device

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("bits", range(1, 9))
def test_bit_planes_round_trip(bits):
    levels = RNG.integers(0, 1 << bits, (17, 23))
    planes = bit_planes(levels, bits)
    assert planes.shape == (bits, 17, 23) and planes.dtype == bool
    assert np.array_equal(from_bit_planes(planes), levels)


def test_24_one_bit_patterns_unpack_exactly():
    planes = RNG.random((24, 31, 29)) > 0.5
    rgb = pack_bits(planes)
    assert rgb.shape == (31, 29, 3) and rgb.dtype == np.uint8
    assert np.array_equal(unpack_bits(rgb), planes)
    some = pack_bits(planes[:5])
    assert np.array_equal(unpack_bits(some, 5), planes[:5]) and not unpack_bits(some)[5:].any()


def test_three_8_bit_patterns_unpack_exactly():
    frames = RNG.integers(0, 256, (3, 12, 14)).astype(np.uint8)
    rgb = pack_bytes(frames)
    assert np.array_equal(unpack_bytes(rgb), frames)
    assert np.array_equal(rgb[..., 1], frames[0]) and np.array_equal(rgb[..., 0], frames[1])


def test_ti_bit_order():
    """Bit position 0 is G0 (LSB of green), 8 is R0, 16 is B0, 23 is B7."""
    assert BIT_NAMES[:3] == ("G0", "G1", "G2") and BIT_NAMES[8] == "R0" and BIT_NAMES[23] == "B7"
    for p, (channel, bit) in {0: (1, 0), 7: (1, 7), 8: (0, 0), 15: (0, 7), 16: (2, 0), 23: (2, 7)}.items():
        one = np.zeros((24, 1, 1), bool)
        one[p] = True
        rgb = pack_bits(one)[0, 0]
        assert rgb[channel] == 1 << bit and rgb.sum() == 1 << bit


@pytest.mark.parametrize("bits", [1, 4, 8])
@pytest.mark.parametrize("lsb_us", [1, 105, 7791])
def test_plane_exposures_sum_exactly_to_each_level(bits, lsb_us):
    levels = np.arange(1 << bits)
    on = level_on_time_us(levels, bits, lsb_us)
    assert on.dtype == np.int64 and np.array_equal(on, levels * lsb_us)
    t = plane_exposures_us(bits, lsb_us)
    assert t.tolist() == [lsb_us << k for k in range(bits)]


@settings(max_examples=60, deadline=None)
@given(total=st.integers(10_000, 5_000_000_000), bits=st.integers(1, 8))
def test_plans_fit_the_device_and_keep_the_dose(total, bits):
    dev = small_device(max_us=3_000_000, min_us=100)
    plan = plan_exposure(total, Mode.BITPLANES, bits, dev) if total >= 100 * ((1 << bits) - 1) else None
    if plan is None:
        return
    assert max(plan.pattern_exposures_us) <= dev.max_exposure_us
    assert min(plan.pattern_exposures_us) >= dev.min_exposure_us
    assert all(isinstance(t, int) for t in plan.pattern_exposures_us)
    assert plan.full_on_us == plan.repetitions * sum(plan.pattern_exposures_us)
    # rounding the LSB up to whole us costs at most one us per level per pass, never less dose
    assert 0 <= plan.full_on_us - total < plan.repetitions * ((1 << bits) - 1)
    assert 0 < plan.dose_scale <= 1


def test_twenty_minute_dose_is_split_into_repeated_sequences():
    dev = small_device(max_us=3_000_000, min_us=105)
    plan = plan_exposure(1_200_000_000, Mode.GREY, 8, dev)
    assert plan.repetitions == 400 and plan.pattern_exposures_us == (3_000_000,)
    planes = plan_exposure(1_200_000_000, Mode.BITPLANES, 8, dev)
    assert max(planes.pattern_exposures_us) <= 3_000_000 and planes.repetitions > 1


def test_exposure_beyond_the_device_limit_refused():
    dev = small_device(max_us=2_000_000, min_us=235)
    with pytest.raises(ExposureError, match="exceeds .* limit of 2000000 us"):
        plan_exposure(60_000_000, Mode.BITPLANES, 8, dev, max_pattern_us=5_000_000)
    with pytest.raises(ExposureError, match="below .* minimum of 235 us"):
        plan_exposure(10_000, Mode.BITPLANES, 8, dev)
    with pytest.raises(ExposureError, match="minimum"):
        plan_exposure(100, Mode.DITHER, 1, dev)
    tiny = small_device(max_us=1000, min_us=200)
    with pytest.raises(ExposureError, match="use fewer bits"):
        plan_exposure(10_000_000, Mode.BITPLANES, 8, tiny)


def test_out_of_range_packing_is_a_render_error():
    with pytest.raises(RenderError, match=r"do not fit in 3 bits: allowed \[0, 7\]"):
        bit_planes(np.array([0, 8]), 3)
    with pytest.raises(RenderError, match=r"do not fit"):
        bit_planes(np.array([-1, 2]), 3)
    with pytest.raises(RenderError, match="bits=0"):
        bit_planes(np.array([0]), 0)
    with pytest.raises(RenderError, match="1 to 24 one-bit"):
        pack_bits(np.zeros((25, 2, 2), bool))
    with pytest.raises(RenderError, match="1 to 3 eight-bit"):
        pack_bytes(np.zeros((4, 2, 2), np.uint8))


def test_exposure_beyond_the_step_limit_refused_before_planning():
    dev = small_device(max_us=2_000_000, min_us=100)
    with pytest.raises(ExposureError, match=f"at most {MAX_EXPOSURE_US} us"):
        plan_exposure(MAX_EXPOSURE_US + 1, Mode.BITPLANES, 8, dev)
    with pytest.raises(ExposureError, match="mode='video' must be one of"):
        plan_exposure(1_000_000, "video", 8, dev)
    with pytest.raises(ExposureError, match="bits=0"):
        plan_exposure(1_000_000, Mode.BITPLANES, 0, dev)
    assert plan_exposure(MAX_EXPOSURE_US, Mode.GREY, 8, dev).repetitions == 500_000


def test_grey_patterns_respect_the_minimum_of_their_bit_depth():
    """A DLPC350 8-bit pattern needs 8333 us (the profile's table), not the 1-bit 235 us."""
    from pathlib import Path

    from maskgen.projector.devices import read_device

    dev = read_device(Path(__file__).resolve().parents[2] / "templates" / "devices" / "lcr4500.toml")
    assert dev.min_exposure_for_bits(8) > dev.min_exposure_us
    with pytest.raises(ExposureError, match=f"minimum of {dev.min_exposure_for_bits(8)} us per 8-bit"):
        plan_exposure(dev.min_exposure_for_bits(8) - 1, Mode.GREY, 8, dev)
    plan = plan_exposure(dev.min_exposure_for_bits(8), Mode.GREY, 8, dev)
    assert plan.pattern_exposures_us == (dev.min_exposure_for_bits(8),)
    # dithered 1-bit patterns and bit-planes keep the 1-bit minimum
    assert plan_exposure(dev.min_exposure_us, Mode.DITHER, 1, dev).pattern_exposures_us[0] == dev.min_exposure_us
