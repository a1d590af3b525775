"""Height-map targets: a CSV grid and a 16-bit PNG of the same surface read the same."""
import numpy as np
import pytest
from PIL import Image

from maskgen.design.setup import make_target
from maskgen.errors import DesignError


def test_csv_and_png_height_maps_agree_and_keep_their_orientation(tmp_path):
    xs = np.linspace(-2, 2, 21)                      # 0.2 mm pitch, centred
    height = lambda x, y: 0.1 * (x + 2) + 0.3 * (y + 2) ** 2 / 4  # noqa: E731 (asymmetric)
    with open(tmp_path / "t.csv", "w") as fh:
        fh.write("x_mm,y_mm,z_mm\n")
        for x in xs:
            for y in xs:
                fh.write(f"{x},{y},{height(x, y)}\n")
    z = height(xs[None, :], xs[::-1, None])          # image rows top-down: y decreasing
    scale = float(z.max())
    Image.fromarray(np.round(z / scale * 65535).astype(np.uint16)).save(
        tmp_path / "t.png", dpi=(25.4 / 0.2, 25.4 / 0.2))
    pts = np.array([[-1.5, 1.0], [0.3, -1.7], [1.2, 1.9]])
    csv_target = make_target({"target": str(tmp_path / "t.csv"), "size": 4})
    png_target = make_target({"target": str(tmp_path / "t.png"), "size": 4, "height_scale": scale})
    want = height(pts[:, 0], pts[:, 1])
    assert csv_target(pts)[0] == pytest.approx(want, abs=1e-6)
    assert png_target(pts)[0] == pytest.approx(want, abs=2e-4)   # 16-bit levels
    assert csv_target(pts)[2] == pytest.approx(0.3 * (pts[:, 1] + 2) / 2, abs=1e-4)


def test_png_target_needs_its_height_scale(tmp_path):
    Image.fromarray(np.zeros((8, 8), np.uint16)).save(tmp_path / "t.png", dpi=(100, 100))
    with pytest.raises(DesignError, match="height-scale"):
        make_target({"target": str(tmp_path / "t.png"), "size": 4})


def _png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header claims ``width x height`` grey pixels, with no image data."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b"")


@pytest.mark.parametrize("size", [(20000, 10000), (40, 40)])
def test_unreadable_or_huge_png_target_is_one_line_not_a_traceback(tmp_path, size):
    # 200 Mpx is past Pillow's decompression-bomb limit (a DecompressionBombError, not an
    # OSError); 40 x 40 with no image data is a truncated file.
    from maskgen.design.setup import read_png_target
    from maskgen.errors import FileFormatError

    path = tmp_path / "t.png"
    path.write_bytes(_png_header_only(*size))
    with pytest.raises(FileFormatError, match="not a readable PNG height map"):
        read_png_target(path, 1.0)
