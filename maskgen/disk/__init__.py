"""Grey-scale azimuthal disks: target surfaces, inverse design, forward problem.

A disk (or annulus) with a concentric-circle director, lit with a radially varying
stimulus ``lambda_par(R)``, becomes a surface of revolution ``psi(rho)`` (docs/physics.md
§4, paper eqs 2-14).  Modules, bottom up:

* :mod:`~maskgen.disk.targets` -- the surfaces ``psi(rho)`` (cone, sphere cap,
  truncated cone, cylinder, constant negative K, a CSV profile);
* :mod:`~maskgen.disk.reference` -- ``R(rho)`` of eq. 6 and the meridian length of a sheet;
* :mod:`~maskgen.disk.inverse` -- :func:`design`: ``lambda_par(R)`` for a target (eqs 6-7);
* :mod:`~maskgen.disk.forward` -- :func:`forward_shape`: the shape a ``lambda_par(R)`` makes;
* :mod:`~maskgen.disk.feasibility` -- range and embedding checks with the radii named;
* :mod:`~maskgen.disk.closed_forms` -- eqs 9-14 as independent test routes.
"""
from maskgen.disk.forward import Shape, forward_shape
from maskgen.disk.inverse import DEFAULT_LAM_MIN, Design, design
from maskgen.disk.reference import ReferenceMap, meridian_length
from maskgen.disk.targets import (Cylinder, NegativeK, Profile, SphereCap, Target, TruncatedCone,
                                  UniformCone)

__all__ = ["Cylinder", "DEFAULT_LAM_MIN", "Design", "NegativeK", "Profile", "ReferenceMap",
           "Shape", "SphereCap", "Target", "TruncatedCone", "UniformCone", "design",
           "forward_shape", "meridian_length"]
