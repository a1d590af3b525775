"""Binary DMDs: bit-planes, exposure schedules in integer microseconds, 24-bit packing.

A DMD mirror is on or off, so a ``b``-bit level ``g`` is shown as ``b`` binary
bit-planes, plane ``k`` holding bit ``k`` of every level and lit for ``2**k * t_lsb``
us.  A level is then on for exactly ``sum_k bit_k(g) 2**k t_lsb = g * t_lsb`` us:
integer microseconds, no rounding anywhere.  A dose longer than one pass allows
(the longest plane ``2**(b-1) t_lsb`` must fit the device's per-pattern limit) is
split into ``n`` repetitions of the same pass.

Packing into 24-bit RGB images (TI DLPC350 / DLPC900 pattern images): bit position
``p`` of a pixel is, as the controllers number it::

    p:     0 .. 7      8 .. 15     16 .. 23
    bit:   G0 .. G7    R0 .. R7    B0 .. B7       (G0 = least significant green bit)

so 24 one-bit patterns fill positions 0..23 and three 8-bit patterns are G, R, B
(pattern 0 = G7:G0, 1 = R7:R0, 2 = B7:B0).  Arrays here are ``(H, W, 3)`` in R, G, B
channel order, as PNG stores them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from maskgen.errors import RenderError
from maskgen.projector.devices import Device, ExposureError

#: Bit position -> channel name, TI order (DLPC350 programmer's guide pattern numbers).
BIT_NAMES = tuple(f"{c}{i}" for c in "GRB" for i in range(8))
#: Channel (R=0, G=1, B=2) and bit within it, for each bit position 0..23.
_CHANNEL = np.array([1] * 8 + [0] * 8 + [2] * 8)
_SHIFT = np.tile(np.arange(8), 3)
#: Longest exposure of one step, us (10**6 s, 11.6 days): far beyond any dose, and every
#: on-time sum stays an exact int64 in a driver.
MAX_EXPOSURE_US = 10**12


class Mode(str, Enum):
    """How grey levels are shown.

    ``BITPLANES``: ``b`` one-bit planes with binary-weighted exposures;
    ``GREY``: one ``b``-bit pattern (the controller or video projector times the bits);
    ``DITHER``: one dithered 1-bit pattern.
    """

    BITPLANES = "bitplanes"
    GREY = "grey"
    DITHER = "dither"


def bit_planes(levels: np.ndarray, bits: int) -> np.ndarray:
    """Integer levels ``(...)`` -> ``(bits, ...) bool``, plane ``k`` = bit ``k`` (LSB first)."""
    if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)) or not 1 <= bits <= 16:
        raise RenderError(f"bits={bits!r} must be an integer in [1, 16]")
    lv = np.asarray(levels)
    if lv.size and (int(lv.min()) < 0 or int(lv.max()) >= 1 << bits):
        raise RenderError(f"levels in [{int(lv.min())}, {int(lv.max())}] do not fit in {bits} bits: "
                          f"allowed [0, {(1 << bits) - 1}]")
    lv = lv.astype(np.uint16)
    shifts = np.arange(bits, dtype=np.uint16).reshape((bits,) + (1,) * lv.ndim)
    return ((lv[None] >> shifts) & 1).astype(bool)


def from_bit_planes(planes: np.ndarray) -> np.ndarray:
    """Inverse of :func:`bit_planes`: ``(bits, H, W) bool`` -> ``(H, W) uint8``."""
    p = np.asarray(planes, dtype=np.uint16)
    weights = (1 << np.arange(p.shape[0], dtype=np.uint16)).reshape((-1,) + (1,) * (p.ndim - 1))
    return (p * weights).sum(axis=0).astype(np.uint8)


def pack_bits(planes: np.ndarray) -> np.ndarray:
    """Up to 24 one-bit planes ``(N, H, W) bool`` -> ``(H, W, 3) uint8`` RGB.

    Plane ``i`` goes to bit position ``i`` (see the module docstring); unused
    positions are 0.
    """
    planes = np.asarray(planes, dtype=bool)
    n = planes.shape[0]
    if not 1 <= n <= 24:
        raise RenderError(f"{n} planes: a 24-bit image holds 1 to 24 one-bit patterns")
    rgb = np.zeros(planes.shape[1:] + (3,), dtype=np.uint8)
    for p in range(n):
        rgb[..., _CHANNEL[p]] |= planes[p].astype(np.uint8) << int(_SHIFT[p])
    return rgb


def unpack_bits(rgb: np.ndarray, n: int = 24) -> np.ndarray:
    """``(H, W, 3) uint8`` -> the first ``n`` one-bit planes ``(n, H, W) bool``."""
    rgb = np.asarray(rgb, dtype=np.uint8)
    return np.stack([(rgb[..., _CHANNEL[p]] >> _SHIFT[p]) & 1 for p in range(n)]).astype(bool)


def pack_bytes(frames: np.ndarray) -> np.ndarray:
    """Up to 3 eight-bit patterns ``(N, H, W) uint8`` -> ``(H, W, 3)``: pattern 0 in G, 1 in R, 2 in B."""
    frames = np.asarray(frames, dtype=np.uint8)
    n = frames.shape[0]
    if not 1 <= n <= 3:
        raise RenderError(f"{n} patterns: a 24-bit image holds 1 to 3 eight-bit patterns")
    rgb = np.zeros(frames.shape[1:] + (3,), dtype=np.uint8)
    for i, channel in enumerate((1, 0, 2)[:n]):
        rgb[..., channel] = frames[i]
    return rgb


def unpack_bytes(rgb: np.ndarray, n: int = 3) -> np.ndarray:
    """Inverse of :func:`pack_bytes`: the first ``n`` eight-bit patterns ``(n, H, W)``."""
    rgb = np.asarray(rgb, dtype=np.uint8)
    return np.stack([rgb[..., c] for c in (1, 0, 2)[:n]])


def plane_exposures_us(bits: int, lsb_us: int) -> np.ndarray:
    """Binary-weighted plane exposures ``(bits,) int64``: ``2**k * lsb_us``, us."""
    return (np.int64(lsb_us) << np.arange(bits, dtype=np.int64))


def level_on_time_us(levels: np.ndarray, bits: int, lsb_us: int) -> np.ndarray:
    """On-time of each level in one pass, summed over its set bit-planes, us (int64)."""
    planes = bit_planes(np.asarray(levels), bits)
    t = plane_exposures_us(bits, lsb_us)
    return np.tensordot(t, planes.astype(np.int64), axes=1)


@dataclass(frozen=True)
class ExposurePlan:
    """One step's timing: patterns per pass, their exposures, and how many passes.

    Attributes
    ----------
    mode : Mode
    bits : int
        Bits per level.
    pattern_exposures_us : tuple of int
        Exposure of each pattern of one pass, us (bit-planes: ``2**k t_lsb``).
    repetitions : int
        Passes.
    requested_us : int
        Exposure asked for, us.
    full_on_us : int
        On-time of the full-scale level over all passes, us.
    """

    mode: Mode
    bits: int
    pattern_exposures_us: tuple[int, ...]
    repetitions: int
    requested_us: int
    full_on_us: int

    @property
    def lsb_us(self) -> int | None:
        return self.pattern_exposures_us[0] if self.mode is Mode.BITPLANES else None

    @property
    def dose_scale(self) -> float:
        """Requested / delivered full-scale on-time, in (0, 1] (whole-us rounding up)."""
        return self.requested_us / self.full_on_us

    def describe(self) -> dict:
        return {"mode": self.mode.value, "bits": self.bits, "lsb_us": self.lsb_us,
                "pattern_exposures_us": list(self.pattern_exposures_us),
                "repetitions": self.repetitions, "requested_us": self.requested_us,
                "full_scale_on_time_us": self.full_on_us,
                "pass_duration_us": int(sum(self.pattern_exposures_us)),
                "dose_rounding_relative": self.full_on_us / self.requested_us - 1.0}


def plan_exposure(total_us: int, mode: Mode | str, bits: int, device: Device, *,
                  max_pattern_us: int | None = None) -> ExposurePlan:
    """Split an exposure of ``total_us`` into passes the device can show.

    Parameters
    ----------
    total_us : int
        Exposure at full scale (the design's intensities are time averages over it), us.
    mode : Mode
    bits : int
        Level depth (``DITHER``: 1).
    device : Device
        Per-pattern limits ``min_exposure_us``, ``max_exposure_us``.
    max_pattern_us : int, optional
        A lower cap of the user's (e.g. firmware), us; beyond the device's maximum is
        refused.

    Raises
    ------
    ExposureError
        An exposure beyond :data:`MAX_EXPOSURE_US`, a cap beyond the device limit, or
        patterns that would be shorter than the device's minimum.
    """
    try:
        mode = Mode(mode)
    except ValueError:
        raise ExposureError(f"mode={mode!r} must be one of {', '.join(m.value for m in Mode)}") from None
    if isinstance(total_us, bool) or not isinstance(total_us, (int, np.integer)) or total_us < 1:
        raise ExposureError(f"exposure={total_us!r} us must be a whole number of us >= 1")
    if total_us > MAX_EXPOSURE_US:
        raise ExposureError(f"exposure={total_us} us must be at most {MAX_EXPOSURE_US} us "
                            f"({MAX_EXPOSURE_US / 1e6:g} s)")
    if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)) or not 1 <= bits <= 16:
        raise ExposureError(f"bits={bits!r} must be an integer in [1, 16]")
    total_us = int(total_us)
    cap = device.max_exposure_us
    if max_pattern_us is not None:
        if isinstance(max_pattern_us, bool) or not isinstance(max_pattern_us, int) or max_pattern_us < 1:
            raise ExposureError(f"max_pattern_exposure_us={max_pattern_us!r} must be an integer >= 1")
        if max_pattern_us > cap:
            raise ExposureError(f"max_pattern_exposure_us={max_pattern_us} exceeds {device.name}'s "
                                f"limit of {cap} us per pattern")
        cap = max_pattern_us
    if mode is Mode.BITPLANES:
        weight = (1 << bits) - 1
        lsb_max = cap >> (bits - 1)
        if lsb_max < device.min_exposure_us:
            raise ExposureError(f"{bits} bit-planes need a largest plane of 2^{bits - 1} x "
                                f"{device.min_exposure_us} us, beyond the {cap} us per-pattern "
                                "limit; use fewer bits")
        n = max(1, math.ceil(total_us / (weight * lsb_max)))
        # rounding up: the dose is never short, and the frame is dimmed by dose_scale <= 1
        lsb = max(1, math.ceil(total_us / (n * weight)))
        if lsb < device.min_exposure_us:
            raise ExposureError(
                f"an exposure of {total_us} us over {bits} bit-planes gives a least-significant "
                f"plane of {lsb} us, below {device.name}'s minimum of {device.min_exposure_us} us "
                f"per pattern; expose for at least {weight * device.min_exposure_us} us or use fewer bits")
        return ExposurePlan(mode, bits, tuple(int(t) for t in plane_exposures_us(bits, lsb)), n,
                            total_us, n * weight * lsb)
    n = max(1, math.ceil(total_us / cap))
    pattern = math.ceil(total_us / n)
    depth = 1 if mode is Mode.DITHER else bits
    # a b-bit pattern's own minimum (DLPC350/900 tables); a 1-bit pattern (dithered
    # frame, reset flash) has the profile's min_exposure_us even on a grey-only device
    floor = device.min_exposure_us if depth == 1 else device.min_exposure_for_bits(depth)
    if pattern < floor:
        raise ExposureError(f"an exposure of {total_us} us is below {device.name}'s minimum of "
                            f"{floor} us per {depth}-bit pattern")
    return ExposurePlan(mode, 1 if mode is Mode.DITHER else bits, (int(pattern),), n, total_us,
                        n * int(pattern))
