"""The design report: one self-contained, offline HTML page per design.

:func:`maskgen.report.html.html_bytes` turns a :class:`~maskgen.report.html.DesignReport`
into bytes; :mod:`maskgen.report.design` assembles one from a layout, a grey-scale
disk or a relaxed scene; :mod:`maskgen.report.shape` makes the meshes of the 3D view.
"""
from maskgen.report.html import DesignReport, Figure, Picture, html_bytes

__all__ = ["DesignReport", "Figure", "Picture", "html_bytes"]
