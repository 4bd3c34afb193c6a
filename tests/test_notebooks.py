"""Execute every notebook in ``notebooks/`` in small mode, so that they never rot.

Each notebook runs in a fresh ``python3`` kernel (nbclient) with ``GRASPOPT_NB_SMALL=1``
(tiny sizes), from the ``notebooks/`` folder, with this checkout first on ``PYTHONPATH``;
any cell error fails the test and names the cell.  Needs ``nbclient``, ``nbformat`` and
``ipykernel`` (the test extra); skipped with a message only when nbclient is missing.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from needs import needs

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
TIMEOUT = 120  # seconds per cell; the three notebooks take ~20 s in all in small mode


def test_there_are_notebooks():
    assert [p.name for p in NOTEBOOKS] == ["01_quickstart.ipynb", "02_exact_vs_polyhedral.ipynb",
                                           "03_benchmark_report.ipynb"]


@needs("matplotlib", "fcl", "highspy", "ecos", "qoco", "qpsolvers")
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, monkeypatch, tmp_path):
    nbclient = pytest.importorskip("nbclient", reason="nbclient is not installed: pip install '.[test]' "
                                   "to execute the notebooks")
    import nbformat
    from nbclient.exceptions import CellExecutionError

    monkeypatch.setenv("GRASPOPT_NB_SMALL", "1")
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # the notebooks' temporary folders go here
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, kernel_name="python3", timeout=TIMEOUT,
                                     resources={"metadata": {"path": str(path.parent)}})
    try:
        client.execute()
    except CellExecutionError as exc:
        pytest.fail(f"{path.name}: a cell failed:\n{exc}", pytrace=False)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
    images = sum("image/png" in o.get("data", {}) for c in nb.cells if c.cell_type == "code"
                 for o in c.get("outputs", []))
    assert images >= 2, f"{path.name}: expected pictures in the outputs, got {images}"
