"""Batched exact-cone analyses: many grasps in one call.

:func:`force_closure` takes arrays ``(N, m, 3)`` of points and normals and
returns arrays of verdicts, margins and certificates;
:func:`force_closure_mixed` takes one array per grasp when the contact
counts differ; :func:`min_friction` brackets the smallest common friction
coefficient giving force closure; :func:`distribute_forces` gives the contact
forces of least total normal force that balance one external wrench per grasp.  A compiled kernel
(numba, ``pip install "graspopt[batch]"``) solves the margin program of
every grasp; every answer is measured again from the input arrays by checks
separate from the solver, and the grasps it cannot settle are decided by
:func:`graspopt.force_closure` one by one, so each verdict has a checked
witness or certificate whichever path produced it.
The first call in a fresh environment compiles the kernel (20-40 s,
cached on disk afterwards).
"""

from ._distribute import BatchDistribution, distribute_forces
from ._force_closure import BatchForceClosure, force_closure
from ._min_friction import BatchMinFriction, min_friction
from ._mixed import force_closure_mixed

__all__ = ["BatchDistribution", "BatchForceClosure", "BatchMinFriction", "distribute_forces", "force_closure",
           "force_closure_mixed", "min_friction"]
