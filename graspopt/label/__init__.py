"""Labelling a mesh collection: grasps for every mesh of a folder, one grasp file per mesh.

:func:`label` (also ``graspopt.label`` and the command ``graspopt label``) runs the grasp synthesis
of ``graspopt synthesize`` with one set of :class:`LabelSettings` on every mesh, in this process, a
process pool or on a Dask cluster, and writes Parquet or JSON-lines rows (:mod:`graspopt.label.schema`)
with a status record per mesh.  Reruns skip the meshes already labelled with the same settings.

Nothing heavy is imported here: pyarrow and dask load only when a run needs them.
"""

from .run import LabelSummary, label
from .schema import COLUMNS, read_grasps
from .settings import LabelSettings

__all__ = ["label", "LabelSummary", "LabelSettings", "COLUMNS", "read_grasps"]
