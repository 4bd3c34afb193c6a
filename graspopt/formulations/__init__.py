"""Grasp -> ConicProgram.  One module per analysis; each knows nothing about solvers.

All programs share the variable layout of :mod:`graspopt.cones`: the local
contact force coordinates ``x`` first, then any auxiliary scalars -- except
the kernel form of the force-closure program, whose variables are the
coordinates ``y`` of ``x = N y`` in a basis ``N`` of the internal forces
(:class:`~graspopt.formulations.force_closure.MarginProgram` maps back).
Structural parts (sparsity pattern, constant entries) are cached per layout
structure; the numbers are set on every call.
"""

from .force_closure import force_closure_program
from .distribution import distribution_program
from .resistance import resistance_program

__all__ = ["force_closure_program", "distribution_program", "resistance_program"]
