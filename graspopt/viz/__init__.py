"""Pictures of grasps: synthesised grasps on a mesh, and typed-in grasps with their forces.

* :func:`plot_grasps` -- an object mesh with its best grasps, one panel per
  grasp: contact points, friction cones, outward normals, and for
  parallel-jaw grasps the jaws and the palm of the gripper (fingertips for
  multi-finger grasps), each seen from a direction chosen for that grasp.
* :func:`plot_grasp_analysis` -- a typed-in :class:`~graspopt.Grasp` (no
  mesh): contacts, normals, friction cones, and optionally the witness
  forces and the separating wrench returned by an analysis.  Planar grasps
  get a 2-D plot, spatial ones a 3-D plot.

Both return a :class:`matplotlib.figure.Figure` and, given a ``path``,
write it there atomically.  For an interactive 3-D view (or a GLB file) see
:mod:`graspopt.scene`, which needs no matplotlib.

Conventions are those of :mod:`graspopt.grasp`: outward normals, fingers
push, so a friction cone has its apex at the contact and opens *into* the
object along ``-normal`` with half-angle ``atan(mu)``; an elliptic contact's
cone has semi-axes ``mu`` along its first tangent axis ``t1`` and ``mu2``
along ``t2`` per unit normal force.  Lengths are drawn in
millimetres (:func:`plot_grasps`) or in millimetres or metres, whichever
reads better (:func:`plot_grasp_analysis`).

matplotlib (``pip install "graspopt[viz]"``) is imported inside the
functions, with figures on its non-interactive Agg canvas, so importing
:mod:`graspopt` never touches matplotlib and never switches your program's
pyplot backend.  All geometry is vectorised; Python loops run only over the
few grasps and contacts drawn.
"""

from .analysis import plot_grasp_analysis
from .grasps import plot_grasps

__all__ = ["plot_grasps", "plot_grasp_analysis"]
