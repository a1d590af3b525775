"""Reading the photos and images the projector workflow takes (camera shots, flat fields)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from maskgen.errors import FileFormatError


def read_image(path: str | Path, what: str) -> np.ndarray:
    """An image file as an array (grey, RGB or 16-bit), with one-line errors."""
    path = Path(path)
    if not path.exists():
        raise FileFormatError(f"{what} {path}: no such file")
    try:
        with Image.open(path) as image:
            image.load()
            if image.mode in ("I;16", "I;16B", "I;16L", "I", "F"):
                return np.asarray(image, dtype=np.float64)
            return np.asarray(image.convert("RGB" if image.mode in ("RGB", "RGBA", "P") else "L"))
    except (OSError, ValueError) as exc:
        raise FileFormatError(f"{what} {path}: not a readable image ({exc})") from None
