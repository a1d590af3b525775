"""The pixel limit's advice is exact: the dpi it names fits, one more does not."""
import re

import pytest

from maskgen.errors import RenderError
from maskgen.render.options import RasterGrid


@pytest.mark.parametrize("width_mm, height_mm, dpi", [(30, 30, 20000), (30, 30, 100000),
                                                      (117.3, 41.9, 60000)])
def test_suggested_dpi_is_the_largest_that_fits(width_mm, height_mm, dpi):
    with pytest.raises(RenderError) as info:
        RasterGrid.for_page(width_mm, height_mm, dpi)
    best = int(re.search(r"use --dpi (\d+) or lower", str(info.value)).group(1))
    RasterGrid.for_page(width_mm, height_mm, best)  # fits (no pixels are allocated)
    with pytest.raises(RenderError):
        RasterGrid.for_page(width_mm, height_mm, best + 1)
