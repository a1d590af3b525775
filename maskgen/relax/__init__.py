"""Embedded shell relaxer: mesh + target metric -> shell energy -> Newton minimiser.

Public face: :class:`ShellEnergy` (stretch + bend energy with analytic derivatives),
:func:`relax` (Newton with PSD projection, then the true Hessian) and their enums and
result objects.
"""
from maskgen.relax.energy import (ALPHA_INCOMPRESSIBLE, BETA_INCOMPRESSIBLE, BendingModel,
                                  EnergyParts, HessianProjection, ShellEnergy)
from maskgen.relax.solver import (HessianPolicy, RelaxHistory, RelaxResult, RelaxStatus,
                                  pinned_dofs, relax)
from maskgen.relax.types import Mesh, MetricField

__all__ = ["ALPHA_INCOMPRESSIBLE", "BETA_INCOMPRESSIBLE", "BendingModel", "EnergyParts",
           "HessianPolicy", "HessianProjection", "Mesh", "MetricField", "RelaxHistory",
           "RelaxResult", "RelaxStatus", "ShellEnergy", "pinned_dofs", "relax"]
