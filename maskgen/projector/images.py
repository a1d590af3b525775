"""Reading the photos and images the projector workflow takes (camera shots, flat fields)."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from PIL import Image

from maskgen.errors import FileFormatError
from maskgen.resources import image_size, photos_bytes, require


def require_images(paths, what: str = "photo(s)") -> None:
    """Refuse reading ``paths`` (kept together, each worked on in turn) above the memory
    budget (:func:`maskgen.resources.photos_bytes`), before any is decoded."""
    sizes = [s for s in (image_size(p) for p in paths if Path(p).is_file()) if s is not None]
    if sizes:
        largest = max(sizes)[0]
        require(f"reading {len(sizes)} {what} ({sum(p for p, _ in sizes) / 1e6:.3g} Mpx, the largest "
                f"{largest / 1e6:.3g} Mpx)", photos_bytes(sizes),
                "use photos with fewer pixels (crop or bin them) or fewer photos")


def read_image(path: str | Path, what: str) -> np.ndarray:
    """An image file as an array (grey, RGB or 16-bit), with one-line errors; refused
    before decoding if it would not fit the memory budget."""
    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"{what} {path}: no such file")
    require_images([path], f"{what} image(s)")
    try:
        with warnings.catch_warnings():  # Pillow's bomb warning: the estimate above decides
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            image = Image.open(path)
        with image:
            image.load()
            if image.mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                return np.asarray(image, dtype=np.float64)
            return np.asarray(image.convert("RGB" if image.mode in ("RGB", "RGBA", "P") else "L"))
    except (OSError, ValueError, Image.DecompressionBombError) as exc:
        raise FileFormatError(f"{what} {path}: not a readable image ({exc})") from None
