"""One root error; each subclass also inherits the built-in it refines.

The CLI maps any :class:`MaskgenError` to one line on stderr and exit code 2
(bad input); a check that ran and failed, or a solve that did not converge, is reported
by the command itself with exit code 1.
"""


class MaskgenError(Exception):
    """Root of every error maskgen raises on purpose."""


class MaterialError(MaskgenError, ValueError):
    """Stretches for which no compatible interface exists, or out-of-range values."""


class PatternError(MaskgenError, ValueError):
    """Pattern parameters outside their allowed range."""


class GeometryError(MaskgenError, ValueError):
    """Geometry that cannot be built or read (self-intersection, empty, degenerate)."""


class RenderError(MaskgenError, ValueError):
    """Rendering options outside their allowed range."""


class OutputExistsError(MaskgenError, FileExistsError):
    """An output file exists and overwriting was not asked for."""


class OutputCollisionError(MaskgenError, ValueError):
    """Two outputs of one command (or an output and an input) are the same file."""


class OutputWriteError(MaskgenError, OSError):
    """An output could not be written (disk full, read-only folder...); names the file."""


class ResourceError(MaskgenError, ValueError):
    """A request whose estimated memory or output size is above the allowed limit."""


class TemplateError(MaskgenError, ValueError):
    """A template file with unknown keys or ill-typed values."""


class FileFormatError(MaskgenError, ValueError):
    """An input file that cannot be parsed as the format it claims."""


class UnmeasurableError(FileFormatError):
    """Mask geometry that cannot be fully measured (so a check never passes it)."""


class DesignError(MaskgenError, ValueError):
    """An inverse-design target that cannot be made (no embedding, lambda out of reach)."""


class CalibrationError(MaskgenError, ValueError):
    """Calibration data that cannot be fitted, or a request outside the calibrated domain."""
