"""Memory this process may use, and what a step will need, checked before it allocates.

Every large allocation in maskgen (a PNG raster, a grey-scale map, a radial grid, a
layout of thousands of cells, a relaxation mesh and its sparse factorisation, the
projector frames of a sequence, camera photos, a checkerboard frame) first estimates
its peak resident memory from its inputs (pixels, samples, cells, teeth, vertices,
mirrors x steps x bit-planes, photo pixels read from the file headers) and calls
:func:`require`, which refuses -- a one-line
:class:`~maskgen.errors.ResourceError` naming the estimate, the limit and the option
that brings the estimate down -- above the memory budget:

* the budget is ``--max-memory`` (``maskgen --max-memory 2G COMMAND ...``, or the
  ``MASKGEN_MAX_MEMORY`` environment variable), set for a block of code with
  :func:`memory_budget`;
* by default it is a safe share of what this process may use (:func:`default_budget`):
  half the physical RAM, 80 % of a cgroup (v2 ``memory.max``, v1
  ``memory.limit_in_bytes``) limit, and 80 % of the address space left under
  ``ulimit -v`` (``RLIMIT_AS``) or ``ulimit -d`` (``RLIMIT_DATA``), whichever is least.

An estimate is the process's resident memory now plus what the step adds; the
per-unit costs below were measured by ``bench/resources.py`` (its table, estimate
against measured peak per command, is in ``bench/RESULTS.md``).  They are upper
estimates: refusing a step that would have fitted is a nuisance, starting one that
exhausts the machine is a failure.

Files are checked too: :func:`require_disk_space` refuses an output larger than the
free space of its folder before writing (``maskgen.fileio.atomic_write`` calls it), and
a command's files together are checked before the first is written
(:func:`maskgen.fileio.require_output_space`).
"""
from __future__ import annotations

import contextlib
import contextvars
import json
import math
import os
import re
import resource
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from maskgen.errors import ResourceError

MiB = 1 << 20
GiB = 1 << 30
#: Shares of each limit the default budget keeps (the rest is the system's, other
#: programs', and the estimate's margin of error).
RAM_SHARE = 0.5
LIMIT_SHARE = 0.8
#: Smallest budget accepted: an imported maskgen alone takes ~130 MiB.
MIN_BUDGET = 256 * MiB
#: Limits at or above this are "no limit" (cgroup v1 writes 2**63 - 4096).
_UNLIMITED = 1 << 60

# -- measured per-unit costs (bench/resources.py; bench/RESULTS.md "resources") ---------
# Measured on top of the ~130 MiB an imported maskgen takes, rounded up by 10-25 %.
#: Grey-scale disk map: float64 radius, grey and masks per pixel (33 B measured).
DISK_MAP_BYTES_PER_PIXEL = 40.0
#: Radial grid of a disk design: the chain, its inversion and report arrays (1000 B).
DISK_BYTES_PER_SAMPLE = 1100.0
#: An array cell's geometry, tips and report (6.9 kB, 9.5 kB with the report).
LAYOUT_BYTES_PER_CELL = 10_000.0
#: Relaxation per mesh vertex at 10,000 vertices (the energy's per-face arrays, the
#: sparse Hessian and its factorisation, ~76 kB measured), growing as vertices**0.05
#: more for the factorisation's fill-in.
RELAX_BYTES_PER_VERTEX = 85_000.0
RELAX_FILL_EXPONENT = 0.05
#: Reading a mask file to check it, per byte of file: parse, rings, union, interface
#: segments (measured 82x for SVG, 24x DXF with the child's own peak, 60x GDSII).
READ_BYTES_PER_FILE_BYTE = {".svg": 100.0, ".gds": 75.0, ".dxf": 30.0}
#: Reading and fitting a calibration CSV, per byte of file (36x for 1e5 material rows, 51x
#: for 1e5 projector rows: shorter rows, more of them per byte).
CSV_BYTES_PER_FILE_BYTE = 60.0
#: Reading and snapping a curve CSV, per byte of file: the rows, the curve, its
#: simplification and the deviation's measure in pieces (20x at 1e6 rows, 23.5x at 1e5
#: with the modules snapping imports after the read).
CURVE_CSV_BYTES_PER_FILE_BYTE = 28.0
#: Projector frames (``maskgen frames``), per native mirror of the device (measured with
#: designs filling the field: 40 B on/off, 49 B grey at 78 % of a square field; 81 B for
#: three steps of a 4K sequence, 96 B dithered, 141 B as 8-bit bit-planes):
#: rendering one on/off step (the window's coverage, the stages' buffers, the checks),
#: and one grey-scale step (its supersampled means too);
FRAME_RENDER_BYTES_PER_MIRROR = 44.0
FRAME_GREY_RENDER_BYTES_PER_MIRROR = 64.0
#: every rendered step, kept until it is written (levels, coverage, target, delivered);
FRAME_KEPT_BYTES_PER_MIRROR = 26.0
#: every pattern kept for packing (a bit-plane, a dithered or reset pattern: bool);
FRAME_PATTERN_BYTES_PER_MIRROR = 1.0
#: the dose check of one step (masks, erosion, float32 deviations), dithered frames
#: averaged over tiles with float64 temporaries of the whole box;
FRAME_DOSE_BYTES_PER_MIRROR = 16.0
FRAME_DOSE_DITHERED_BYTES_PER_MIRROR = 40.0
#: packing one image: its patterns stacked, the RGB image and Pillow's copy and encoder.
FRAME_PACK_BYTES_PER_MIRROR = 10.0
#: A checkerboard frame (``maskgen projector checkerboard``): the frame, its bands, PNG.
BOARD_BYTES_PER_MIRROR = 6.0
#: A photo read for registration, a flat field or a preview: its decoded array (times
#: this factor: grey copies) is kept, and the one worked on adds per pixel grey
#: conversions and OpenCV's detection and refinement buffers (two RGB photos of
#: 3 and 12 Mpx each: 30 B per pixel in all).
PHOTO_KEPT_FACTOR = 2.0
PHOTO_WORK_BYTES_PER_PIXEL = 60.0
#: Inverse design (``maskgen design``): each step relaxes the shell (:func:`relax_bytes`
#: of its vertices) and then factorises the same Hessian again for the adjoint solve
#: while the forward shell and the best shape so far are kept (+21 MiB at 310 vertices,
#: +93 MiB at 1892, against 21 and 141 MiB from relax_bytes alone);
DESIGN_ADJOINT_SHARE = 0.5
#: L-BFGS-B's state per design value (20 correction pairs and its workspace, float64,
#: ~360 B) with the design space's interpolation weights and per-face derivatives;
DESIGN_BYTES_PER_VALUE = 1_000.0
#: a height-map target per pixel or grid point: the decoded image, its float64 copies,
#: the bicubic spline's coefficients and FITPACK's workspace; a CSV target per byte of
#: file (Python rows before the grid is filled);
DESIGN_TARGET_BYTES_PER_POINT = 64.0
DESIGN_TARGET_CSV_BYTES_PER_FILE_BYTE = 30.0
#: the intensity map per pixel: pixel centres, sparse interpolation weights, the sheet
#: test, lambda and grey levels, the PNG (+42 MiB for 473 x 473 px: 197 B);
DESIGN_MAP_BYTES_PER_PIXEL = 240.0
#: the error-map PNG: a 900 x 400 px matplotlib figure and matplotlib itself (+20 MiB);
DESIGN_ERROR_MAP_BYTES = 32.0 * MiB
#: the report JSON per mesh vertex (reference and relaxed positions, gap, faces as lists).
DESIGN_REPORT_BYTES_PER_VERTEX = 1_000.0

_budget: contextvars.ContextVar[tuple[int, str] | None] = contextvars.ContextVar(
    "maskgen_memory_budget", default=None)


@dataclass(frozen=True)
class MemoryLimit:
    """One limit on this process's memory: ``bytes`` and where it comes from."""

    bytes: int
    source: str


def _read(path: str | Path) -> str | None:
    try:
        return Path(path).read_text().strip()
    except OSError:
        return None


def _cgroup_limits(proc_cgroup: str = "/proc/self/cgroup",
                   root: str = "/sys/fs/cgroup") -> list[MemoryLimit]:
    """cgroup v2 ``memory.max`` and v1 ``memory.limit_in_bytes`` of this process's
    cgroup and its ancestors (the smallest is what binds)."""
    text = _read(proc_cgroup) or ""
    out = []
    for line in text.splitlines():
        parts = line.split(":", 2)
        if len(parts) != 3:
            continue
        _, controllers, path = parts
        if controllers == "":  # v2 unified hierarchy
            base, name, source = Path(root), "memory.max", "cgroup v2 memory.max"
        elif "memory" in controllers.split(","):
            base = Path(root) / "memory"
            name, source = "memory.limit_in_bytes", "cgroup v1 memory.limit_in_bytes"
        else:
            continue
        rel = Path(path.lstrip("/"))
        # the cgroup's own folder and its ancestors; inside a container the folder is
        # often mounted as the root itself
        for folder in {base / rel, *(base / p for p in rel.parents)}:
            raw = _read(folder / name)
            if raw and raw != "max" and raw.isdigit() and int(raw) < _UNLIMITED:
                out.append(MemoryLimit(int(raw), f"{source} ({folder / name})"))
    return out


def _status_bytes(field: str) -> int | None:
    text = _read("/proc/self/status") or ""
    match = re.search(rf"^{field}:\s+(\d+)\s+kB", text, re.MULTILINE)
    return int(match.group(1)) * 1024 if match else None


def resident_bytes() -> int:
    """This process's resident memory now (``VmRSS``), bytes."""
    rss = _status_bytes("VmRSS")
    if rss is None:  # not Linux: the peak so far is the best we have
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return rss


def memory_limits() -> list[MemoryLimit]:
    """Every limit on the memory this process may use that can be found.

    Physical RAM; cgroup v2/v1 memory limits; ``RLIMIT_AS`` and ``RLIMIT_DATA`` soft
    limits (``ulimit -v``, ``ulimit -d``), as the resident memory they leave room for:
    the limit minus the address space already mapped plus what is resident now.
    """
    out = []
    try:
        ram = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
        if ram > 0:
            out.append(MemoryLimit(int(ram), "physical RAM"))
    except (ValueError, OSError, AttributeError):
        pass
    out.extend(_cgroup_limits())
    mapped = _status_bytes("VmSize")
    for name, flag in (("RLIMIT_AS", "ulimit -v"), ("RLIMIT_DATA", "ulimit -d")):
        soft, _ = resource.getrlimit(getattr(resource, name))
        if soft != resource.RLIM_INFINITY and soft < _UNLIMITED:
            room = soft - (mapped or 0) + resident_bytes()
            out.append(MemoryLimit(max(int(room), 0), f"{name} ({flag} {soft // 1024} kB)"))
    return out


def default_budget() -> tuple[int, str]:
    """``(bytes, why)``: the safe share of the tightest limit (see the module notes)."""
    best = None
    for limit in memory_limits():
        share = RAM_SHARE if limit.source == "physical RAM" else LIMIT_SHARE
        value = int(share * limit.bytes)
        if best is None or value < best[0]:
            best = (value, f"{share:.0%} of the {format_bytes(limit.bytes)} {limit.source}")
    return best if best is not None else (4 * GiB, "no limit found: 4 GiB")


def parse_memory(text: str | int | float) -> int:
    """``"4G"``, ``"512M"``, ``"1.5GiB"``, ``"800MB"`` or a number of bytes -> bytes.

    k/M/G/T are powers of 1024 (as ``ulimit`` and ``free`` count).

    Raises
    ------
    ResourceError
        For anything else, a value that is not positive, or one below
        :data:`MIN_BUDGET`.
    """
    raw = str(text).strip()
    match = re.fullmatch(r"(\d+(?:\.\d*)?|\.\d+)\s*([kKmMgGtT]?)(?:i?[bB])?", raw)
    if not match:
        raise ResourceError(f"max_memory={raw!r} must be a size such as 512M, 4G or 1.5GiB "
                            "(k, M, G, T: powers of 1024)")
    value = float(match.group(1)) * 1024 ** " KMGT".index(match.group(2).upper() or " ")
    if not math.isfinite(value) or value < MIN_BUDGET:
        raise ResourceError(f"max_memory={raw!r} must be at least {format_bytes(MIN_BUDGET)} "
                            "(an imported maskgen alone takes ~130 MiB)")
    return int(value)


def format_bytes(n: float) -> str:
    """``1536 MiB -> "1.5 GiB"``."""
    n = float(n)
    for unit, size in (("TiB", 1 << 40), ("GiB", GiB), ("MiB", MiB), ("kiB", 1024)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


@contextlib.contextmanager
def memory_budget(max_memory: int | str | None, source: str = "--max-memory") -> Iterator[int]:
    """Run a block with a memory budget (``None``: :func:`default_budget`)."""
    if max_memory is None:
        value, why = default_budget()
    else:
        value, why = parse_memory(max_memory), f"{source} {max_memory}"
    token = _budget.set((value, why))
    try:
        yield value
    finally:
        _budget.reset(token)


def budget() -> tuple[int, str]:
    """The budget in force: ``(bytes, why)``."""
    return _budget.get() or default_budget()


def require(step: str, added_bytes: float, advice: str) -> int:
    """Refuse ``step`` if the memory it adds would take the process over the budget.

    Parameters
    ----------
    step : str
        What is about to be allocated, in the user's terms ("a 30000 x 30000 px PNG").
    added_bytes : float
        Its estimated peak on top of what is resident now, bytes.
    advice : str
        The option that brings the estimate down ("lower --dpi").

    Returns
    -------
    int
        The estimated peak resident memory, bytes.

    Raises
    ------
    ResourceError
        ``"<step> needs about X of memory; the budget is Y (why): <advice>, or raise
        --max-memory"``.
    """
    limit, why = budget()
    peak = resident_bytes() + max(float(added_bytes), 0.0)
    _log(step, added_bytes, peak, limit)
    if not peak <= limit:
        raise ResourceError(f"{step} needs about {format_bytes(peak)} of memory, over the "
                            f"{format_bytes(limit)} budget ({why}); {advice}, or raise it with "
                            "maskgen --max-memory SIZE COMMAND ...")
    return int(peak)


def require_disk_space(path: str | os.PathLike, size_bytes: int) -> None:
    """Refuse writing ``size_bytes`` into ``path``'s folder when it has less free space.

    Raises
    ------
    ResourceError
        Naming the file, its size and the free space.
    """
    folder = Path(path).parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return
    if size_bytes > free:
        raise ResourceError(f"{path} would take {format_bytes(size_bytes)} but {folder} has "
                            f"{format_bytes(free)} free; nothing was written there")


def _log(step: str, added: float, peak: float, limit: int) -> None:
    """Append the estimate to ``$MASKGEN_RESOURCE_LOG`` (JSON lines) for
    ``bench/resources.py``, which compares it with the measured peak."""
    target = os.environ.get("MASKGEN_RESOURCE_LOG")
    if not target:
        return
    with open(target, "a", encoding="utf-8") as fh:
        fh.write(json.dumps({"step": step, "added_bytes": float(added), "estimate_bytes": float(peak),
                             "budget_bytes": int(limit)}) + "\n")


# -- estimates ---------------------------------------------------------------------------
def relax_bytes(vertices: float) -> float:
    """Memory a relaxation of a mesh with ``vertices`` adds, bytes."""
    v = max(float(vertices), 1.0)
    return RELAX_BYTES_PER_VERTEX * v * (v / 1e4) ** RELAX_FILL_EXPONENT


def require_file_read(path: str | os.PathLike, per_byte: float, what: str) -> None:
    """:func:`require` for reading ``path``, estimated at ``per_byte`` times its size."""
    try:
        size = os.path.getsize(path)
    except OSError:
        return
    require(f"{what} {os.fspath(path)} ({format_bytes(size)})", size * per_byte,
            "split the file")


def frames_bytes(mirrors: float, grey_steps: "list[bool] | tuple[bool, ...]", patterns: int,
                 patterns_per_image: int, *, dithered: bool = False) -> float:
    """Memory a ``maskgen frames`` run adds, bytes.

    Parameters
    ----------
    mirrors : float
        Native mirrors (pixels) of the device.
    grey_steps : sequence of bool
        For each step in order, whether its design is grey-scale (each step is kept
        once rendered, until the frames are written).
    patterns : int
        Patterns kept for packing besides the steps' own levels (bit-planes, dithered
        and reset patterns).
    patterns_per_image : int
        Patterns stacked into one image (24 one-bit planes of an RGB image).
    dithered : bool
        Dithered frames (their dose check works on the whole box at once).

    The peak is while a step renders with the steps before it kept, or while the dose
    checks and packing run with every step and pattern kept.
    """
    m = max(float(mirrors), 1.0)
    kept = FRAME_KEPT_BYTES_PER_MIRROR * m
    steps = list(grey_steps) or [False]
    rendering = max(kept * k + m * (FRAME_GREY_RENDER_BYTES_PER_MIRROR if grey else
                                    FRAME_RENDER_BYTES_PER_MIRROR)
                    for k, grey in enumerate(steps))
    dose = FRAME_DOSE_DITHERED_BYTES_PER_MIRROR if dithered else FRAME_DOSE_BYTES_PER_MIRROR
    pack = FRAME_PACK_BYTES_PER_MIRROR + patterns_per_image
    writing = (kept * len(steps) + FRAME_PATTERN_BYTES_PER_MIRROR * m * patterns
               + max(dose, pack) * m)
    return max(rendering, writing)


def image_size(path: str | os.PathLike) -> tuple[int, int] | None:
    """``(pixels, bytes of the decoded array)`` of an image file from its header (nothing
    decoded: 16-bit and float images are read as float64, colour as RGB, else 8-bit
    grey, as :func:`maskgen.projector.images.read_image` does); None if unreadable."""
    import warnings

    try:
        from PIL import Image

        with warnings.catch_warnings():  # Pillow's bomb warning: this estimate decides
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            limit, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None  # and its bomb error
            try:
                image = Image.open(path)
            finally:
                Image.MAX_IMAGE_PIXELS = limit
        with image:
            width, height = image.size
            mode = image.mode
    except Exception:  # not an image, or one Pillow refuses: its reader says so in one line
        return None
    pixels = int(width) * int(height)
    per_pixel = 8 if mode in ("I;16", "I;16B", "I;16L", "I", "F") else \
        3 if mode in ("RGB", "RGBA", "P") else 1
    return pixels, pixels * per_pixel


def photos_bytes(sizes: list[tuple[int, int]]) -> float:
    """Memory photos of ``sizes`` (:func:`image_size`) add when all are kept and each is
    worked on in turn (corner detection, flat-field warps, previews), bytes."""
    if not sizes:
        return 0.0
    return (PHOTO_KEPT_FACTOR * sum(b for _, b in sizes)
            + PHOTO_WORK_BYTES_PER_PIXEL * max(p for p, _ in sizes))


def design_bytes(vertices: float, values: float, *, map_pixels: float, error_map: bool,
                 report: bool) -> float:
    """Memory a ``maskgen design`` run adds once its mesh and target are built, bytes.

    Parameters
    ----------
    vertices : float
        Vertices of the relaxation mesh.
    values : float
        Design values (``lam_par`` at the nodes, or per face).
    map_pixels : float
        Pixels of the intensity map (sheet bounding box at ``--dpi``).
    error_map, report : bool
        Whether the error-map PNG and the report JSON are written.

    The steps add up: memory a step frees is seldom given back to the system before the
    maps are drawn (the measured resident size stays near its optimisation peak).
    """
    v = max(float(vertices), 1.0)
    return (relax_bytes(v) * (1.0 + DESIGN_ADJOINT_SHARE) + DESIGN_BYTES_PER_VALUE * float(values)
            + DESIGN_MAP_BYTES_PER_PIXEL * float(map_pixels)
            + (DESIGN_ERROR_MAP_BYTES if error_map else 0.0)
            + (DESIGN_REPORT_BYTES_PER_VERTEX * v if report else 0.0))


def require_design_target(target: str) -> None:
    """:func:`require` for reading a height-map target file (PNG from its header, CSV
    from its size); named targets need nothing."""
    suffix = Path(target).suffix.lower()
    if suffix == ".png":
        size = image_size(target)
        if size is not None:
            require(f"reading the height map {target} ({size[0]:,} px)",
                    DESIGN_TARGET_BYTES_PER_POINT * size[0], "downsample the height map")
    elif suffix == ".csv":
        require_file_read(target, DESIGN_TARGET_CSV_BYTES_PER_FILE_BYTE,
                          "reading the height map")
