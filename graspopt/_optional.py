"""Optional dependencies: import them by name, or fail with the one-line install command.

The core install (numpy, scipy, clarabel, trimesh, rtree, pillow, networkx) runs every analysis, the
quality metrics and multi-finger synthesis.  Other features need an extra::

    pip install "graspopt[synthesis]"   # python-fcl, embreex: collision-checked parallel-jaw synthesis
    pip install "graspopt[viz]"         # matplotlib: pictures
    pip install "graspopt[solvers]"     # qoco, ecos, scs, highspy, daqp, osqp, qpsolvers: more backends
    pip install "graspopt[cvxpy]"       # cvxpy: the modelling path and to_cvxpy
    pip install "graspopt[batch]"       # numba: the compiled batched solver, graspopt.batch
    pip install "graspopt[parquet]"     # pyarrow: Parquet grasp files from graspopt.label
    pip install "graspopt[dask]"        # dask[distributed]: graspopt.label on a Dask cluster
    pip install "graspopt[sim]"         # mujoco, pybullet, coacd: the physics check graspopt.sim (Python >= 3.11)
    pip install "graspopt[all]"         # all of the above
"""

from __future__ import annotations

import importlib
from types import ModuleType

from .errors import MissingDependency

#: import name -> (distribution name, extra that provides it)
EXTRAS: dict[str, tuple[str, str]] = {
    "fcl": ("python-fcl", "synthesis"),
    "embreex": ("embreex", "synthesis"),
    "matplotlib": ("matplotlib", "viz"),
    "qoco": ("qoco", "solvers"),
    "ecos": ("ecos", "solvers"),
    "scs": ("scs", "solvers"),
    "highspy": ("highspy", "solvers"),
    "daqp": ("daqp", "solvers"),
    "osqp": ("osqp", "solvers"),
    "qpsolvers": ("qpsolvers", "solvers"),
    "cvxpy": ("cvxpy", "cvxpy"),
    "numba": ("numba", "batch"),
    "pyarrow": ("pyarrow", "parquet"),
    "dask": ("dask", "dask"),
    "mujoco": ("mujoco", "sim"),
    "pybullet": ("pybullet", "sim"),
    "coacd": ("coacd", "sim"),
    "distributed": ("distributed", "dask"),
}


def install_hint(module: str) -> str:
    """The ``pip install`` command that provides ``module`` (an import name)."""
    dist, extra = EXTRAS.get(module.split(".")[0], (module, "all"))
    return f'pip install "graspopt[{extra}]"'


def require(module: str, feature: str, *, verb: str = "needs") -> ModuleType:
    """Import ``module`` or raise :class:`~graspopt.errors.MissingDependency` naming the extra.

    Parameters
    ----------
    module : str
        Import name, e.g. ``"fcl"`` or ``"matplotlib.figure"``.
    feature : str
        What needs it, for the message (e.g. ``"collision checks of the gripper"``).
    verb : str
        The verb between ``feature`` and the package name: ``"need"`` for a
        plural feature (``require("matplotlib", "pictures", verb="need")``
        gives ``pictures need matplotlib, which is not installed: ...``).
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        top = module.split(".")[0]
        dist = EXTRAS.get(top, (top, "all"))[0]
        raise MissingDependency(f"{feature} {verb} {dist}, which is not installed: {install_hint(top)}",
                                module=top) from None


def available(module: str) -> bool:
    """Whether ``module`` imports (without raising)."""
    try:
        importlib.import_module(module)
    except ImportError:
        return False
    return True
