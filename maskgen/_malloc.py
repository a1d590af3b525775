"""Ask glibc to give freed memory back to the system at once.

Frame rendering allocates and frees many frame-sized arrays (tens of MB each).  glibc's
malloc raises its mmap threshold after such a free, so later arrays of the same size
come from the heap, and freed heap memory is kept until the top of the heap is free
(``M_TRIM_THRESHOLD``, 128 kB, then rising with the mmap threshold).  Resident memory
then creeps above what is live: about 20 MB over a 4K grey frame's working set
(``bench/RESULTS.md``, frames memory).  Setting the trim threshold fixes both
thresholds, as glibc documents for ``mallopt``.  Other C libraries: nothing is done.
"""
from __future__ import annotations

import ctypes
import ctypes.util

M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3


def return_freed_memory(trim_bytes: int = 0, mmap_bytes: int = 1 << 20) -> bool:
    """Fix glibc's trim and mmap thresholds (bytes); False where that is not possible."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    return bool(mallopt(M_TRIM_THRESHOLD, trim_bytes)) and bool(mallopt(M_MMAP_THRESHOLD, mmap_bytes))
