"""Inverse design: a grey-scale ``lam_par`` field for a target shape, by adjoint optimisation
through the shell relaxer (docs/design.md).

Stages: :mod:`~maskgen.design.space` (design nodes -> target metric per face),
:mod:`~maskgen.design.objective` (target height maps, aligned distance),
:mod:`~maskgen.design.adjoint` (sensitivity of the equilibrium to the metric),
:mod:`~maskgen.design.optimize` (L-BFGS-B, coarse to fine), :mod:`~maskgen.design.outputs` (maps, report).
"""
from maskgen.design.objective import HeightTarget, aligned_distance
from maskgen.design.optimize import (DesignProblem, DesignResult, optimise_coarse_to_fine,
                                     optimise_design)
from maskgen.design.space import DesignSpace, Nodes, design_space, director_angle

__all__ = ["DesignProblem", "DesignResult", "DesignSpace", "HeightTarget", "Nodes",
           "aligned_distance", "design_space", "director_angle", "optimise_coarse_to_fine",
           "optimise_design"]
