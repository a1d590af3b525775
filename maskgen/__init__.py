"""maskgen: illumination patterns that shape-program liquid crystal elastomer sheets.

Stages, each a small module: ``material`` (stretches and the compatible angle) ->
``patterns`` (on/off layouts in mm) -> ``check`` (interface compatibility) ->
``render`` (SVG, PNG, DXF, GDSII, JSON report).  The CLI in ``maskgen.cli`` sits on
top and is the only part that does I/O on the user's behalf.
"""
from maskgen._version import __version__

from maskgen.errors import MaskgenError  # noqa: E402
from maskgen.material import Material  # noqa: E402

__all__ = ["MaskgenError", "Material", "__version__"]
