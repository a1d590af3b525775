"""Director fields and the compatible curves they carry (docs/director.md).

>>> from maskgen.director import parse_director
>>> parse_director("azimuthal").kind
'azimuthal'
"""
from maskgen.director.field import Defect, DirectorField, Grid, parse_director
from maskgen.director.trace import TracedCurve, lit_length_mismatch, log_spiral, trace

#: the public API's name for :func:`trace` (``maskgen.trace_compatible``)
trace_compatible = trace

__all__ = ["Defect", "DirectorField", "Grid", "TracedCurve", "lit_length_mismatch",
           "log_spiral", "parse_director", "trace", "trace_compatible"]
