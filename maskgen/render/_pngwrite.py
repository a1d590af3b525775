"""A PNG encoder for large masks: rows streamed band by band, deflated on every core.

A mask is long runs of one grey level broken only where an edge crosses a row, so each
row is written with PNG filter 1 (*Sub*: each byte minus the one left of it): the
filtered row is zero except at the cells where the grey level changes, and it is
built directly from the sparse runs of :func:`maskgen.render._raster.coverage_runs`
without the image ever existing.  Bands are deflated independently (raw deflate,
each ended by a sync flush so the pieces concatenate, as pigz does) in a thread pool
-- zlib releases the GIL -- and joined into one zlib stream whose Adler-32 is
combined from the bands' own.

PNG: https://www.w3.org/TR/png/ (signature, chunks ``IHDR pHYs iTXt IDAT IEND``,
each ``length, type, data, CRC-32``); zlib stream: RFC 1950, deflate: RFC 1951.
"""
from __future__ import annotations

import os
import struct
import zlib
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, Iterable, Iterator

import numpy as np

from maskgen.render._raster import Runs

SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: zlib's run-length strategy: matches at distance 1 only, which is what a Sub-filtered
#: mask is made of; as fast as level 1 and smaller than level 6 (bench/RESULTS.md,
#: "big_layouts")
LEVEL = 1
STRATEGY = zlib.Z_RLE
#: Largest IDAT chunk, bytes
IDAT_BYTES = 1 << 22
_ADLER_BASE = 65521
SUB, NONE = 1, 0


def adler32_combine(adler1: int, adler2: int, length2: int) -> int:
    """Adler-32 of ``a + b`` from ``adler32(a)``, ``adler32(b)`` and ``len(b)`` (zlib's
    ``adler32_combine``, which Python's zlib does not expose)."""
    rem = length2 % _ADLER_BASE
    sum1 = adler1 & 0xFFFF
    sum2 = (rem * sum1) % _ADLER_BASE
    sum1 += (adler2 & 0xFFFF) + _ADLER_BASE - 1
    sum2 += ((adler1 >> 16) & 0xFFFF) + ((adler2 >> 16) & 0xFFFF) + _ADLER_BASE - rem
    sum1 %= _ADLER_BASE
    sum2 %= _ADLER_BASE
    return sum1 | (sum2 << 16)


def _deflate_piece(piece, level: int) -> tuple[bytes, int, int]:
    """``piece``: bytes-like, or ``(bytes-like, its Adler-32[, release])`` when the
    caller knows the checksum (``release`` is called by the stream once deflated)."""
    data, adler = piece[:2] if isinstance(piece, tuple) else (piece, None)
    data = memoryview(data).cast("B")
    engine = zlib.compressobj(level, zlib.DEFLATED, -15, 8, STRATEGY)
    body = engine.compress(data) + engine.flush(zlib.Z_SYNC_FLUSH)
    return body, zlib.adler32(data) if adler is None else adler, len(data)


def sparse_adler32(positions: np.ndarray, values: np.ndarray, length: int) -> int:
    """Adler-32 (RFC 1950) of ``length`` bytes that are zero but ``values`` at the
    ``positions``: ``A = 1 + sum(b_i)``, ``B = length + sum((length - i) b_i)``, mod 65521,
    without the bytes (zlib's pass over a 400 MB mask costs 0.12 s)."""
    v = values.astype(np.int64)
    a = (1 + int(v.sum())) % _ADLER_BASE
    weights = (length - positions.astype(np.int64)) % _ADLER_BASE
    b = (length + int((weights * v % _ADLER_BASE).sum())) % _ADLER_BASE
    return (b << 16) | a


def zlib_stream(pieces: Iterable, *, level: int = LEVEL, workers: int | None = None,
                on_piece: Callable[[], None] | None = None) -> Iterator[bytes]:
    """One zlib stream (RFC 1950) of the concatenated ``pieces`` (bytes-like: bytes or
    C-contiguous arrays, or ``(bytes-like, Adler-32)``), deflated in parallel.

    Yields the stream in order: header, each piece's deflate blocks, the final empty
    block and the Adler-32.  At most ``2 * workers`` pieces are in flight, so memory is
    bounded by the pieces, not the whole image.  ``on_piece`` is called as each piece
    is done (progress).
    """
    workers = max(1, min(4, os.cpu_count() or 1)) if workers is None else workers
    yield bytes([0x78, 0x01 if level < 2 else 0x5E])  # deflate, 32 kB window, level class
    # (the second byte's check bits make the 16-bit header a multiple of 31)
    adler = 1

    def finish(item):
        nonlocal adler
        future, piece = item
        body, a, n = future.result()
        if isinstance(piece, tuple) and len(piece) > 2:
            piece[2]()  # the caller may reuse the piece's memory now
        adler = adler32_combine(adler, a, n)
        if on_piece:
            on_piece()
        return body

    with ThreadPoolExecutor(max_workers=workers) as pool:
        queue = []
        for piece in pieces:
            queue.append((pool.submit(_deflate_piece, piece, level), piece))
            while len(queue) >= 2 * workers:
                yield finish(queue.pop(0))
        for item in queue:
            yield finish(item)
    yield zlib.compressobj(level, zlib.DEFLATED, -15).flush(zlib.Z_FINISH)  # empty final block
    yield struct.pack(">I", adler)


def chunk(kind: bytes, data: bytes) -> bytes:
    """One PNG chunk: length, type, data, CRC-32 of type and data."""
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))


def encode(width_px: int, height_px: int, bit_depth: int, rows: Iterable, *,
           dpi: float, text: dict[str, str], level: int = LEVEL,
           on_piece: Callable[[], None] | None = None) -> bytes:
    """A greyscale PNG from filtered scanlines (each row's filter byte first).

    ``rows`` yields bands of whole filtered rows; ``dpi`` goes into ``pHYs`` as whole
    pixels per metre (what PIL writes), ``text`` into ``iTXt`` chunks (UTF-8,
    uncompressed).
    """
    header = struct.pack(">IIBBBBB", width_px, height_px, bit_depth, 0, 0, 0, 0)
    ppm = int(dpi / 0.0254 + 0.5)
    parts = [SIGNATURE, chunk(b"IHDR", header)]
    parts += [chunk(b"iTXt", key.encode("latin-1") + b"\0\0\0\0\0" + value.encode("utf-8"))
              for key, value in text.items()]
    parts.append(chunk(b"pHYs", struct.pack(">IIB", ppm, ppm, 1)))
    pending = bytearray()
    for piece in zlib_stream(rows, level=level, on_piece=on_piece):
        pending += piece
        while len(pending) >= IDAT_BYTES:
            parts.append(chunk(b"IDAT", bytes(pending[:IDAT_BYTES])))
            del pending[:IDAT_BYTES]
    parts.append(chunk(b"IDAT", bytes(pending)))
    parts.append(chunk(b"IEND", b""))
    return b"".join(parts)


def grey_levels(cover: np.ndarray) -> np.ndarray:
    """Opaque area fraction -> grey ``uint8``: ``round(255 (1 - a))``, ``a`` clipped to [0, 1]."""
    return np.rint(255.0 * (1.0 - np.clip(cover, 0.0, 1.0))).astype(np.uint8)


class Buffers:
    """Band buffers handed back once deflated: a reused buffer only has the bytes its
    last band set cleared, instead of 5 MB allocated, faulted in and zeroed a band."""

    def __init__(self) -> None:
        self._free: list[tuple[np.ndarray, np.ndarray]] = []

    def take(self, rows: int, stride: int) -> np.ndarray:
        for k, (buf, written) in enumerate(self._free):
            if buf.shape == (rows, stride):
                del self._free[k]
                buf.ravel()[written] = 0
                return buf
        return np.zeros((rows, stride), dtype=np.uint8)

    def give(self, buf: np.ndarray, written: np.ndarray) -> None:
        self._free.append((buf, written))


def sub_filtered(runs: Runs, width_px: int, buffers: Buffers | None = None) -> tuple:
    """The band's grey rows PNG-Sub-filtered: ``(rows, width_px + 1) uint8``, filter byte
    first, and its Adler-32; with ``buffers``, also the function that hands the rows'
    memory back.  Nonzero only where the grey level changes (uint8 arithmetic wraps,
    as PNG's filters do)."""
    grey = grey_levels(runs.cover)
    delta = grey.copy()
    same_row = np.concatenate([[False], runs.row[1:] == runs.row[:-1]])
    delta[same_row] = grey[same_row] - grey[np.flatnonzero(same_row) - 1]
    stride = width_px + 1
    out = (np.zeros((runs.rows, stride), dtype=np.uint8) if buffers is None
           else buffers.take(runs.rows, stride))
    out[:, 0] = SUB
    at = runs.row * stride + 1 + runs.col
    out.ravel()[at] = delta
    nonzero = delta != 0
    positions = np.concatenate([np.arange(runs.rows, dtype=np.int64) * stride, at[nonzero]])
    values = np.concatenate([np.full(runs.rows, SUB, dtype=np.uint8), delta[nonzero]])
    adler = sparse_adler32(positions, values, out.size)
    if buffers is None:
        return out, adler
    return out, adler, lambda: buffers.give(out, at)


def unfilter_sub(filtered: np.ndarray) -> np.ndarray:
    """Grey rows ``(rows, width_px) uint8`` back from :func:`sub_filtered` rows."""
    return np.cumsum(filtered[:, 1:], axis=1, dtype=np.uint8)


def bilevel_packed(runs: Runs, width_px: int) -> np.ndarray:
    """Filter-0 rows of a 1-bit PNG: ``(rows, 1 + ceil(width_px / 8)) uint8``, a pixel's
    bit 1 (white, clear) where ``runs.cover`` (winding at its centre) is below 1/2."""
    clear = runs.cover < 0.5
    ends = np.concatenate([runs.col[1:], [width_px]])
    ends[np.concatenate([runs.row[1:] != runs.row[:-1], [True]])] = width_px
    dense = np.repeat(clear, ends - runs.col).reshape(runs.rows, width_px)
    packed = np.packbits(dense, axis=1)
    return np.hstack([np.full((runs.rows, 1), NONE, dtype=np.uint8), packed])
