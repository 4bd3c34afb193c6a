"""How :mod:`graspopt.batch` launches its parallel kernels: one launch at a time, small batches on one thread.

* numba's parallel region is entered by one thread at a time: its "workqueue" threading layer (used
  where neither TBB nor OpenMP is present) aborts on concurrent launches, and one launch uses every
  core anyway, so every parallel kernel runs under :data:`KERNEL_LOCK`.
* A parallel launch waits until every worker thread has been scheduled.  With busy neighbours that
  costs up to ~15 ms (about 9 ms for one grasp's minimum friction while a test suite ran on both
  cores; one thread won up to 10,000 grasps at a load average of 8), while on a quiet machine two
  threads win from ~100 grasps: batches below :data:`SERIAL_BELOW` grasps run on one thread, which
  bounds the loss under load to about 1.5x.  ``numba.set_num_threads`` applies to the calling thread
  only, so other threads keep their own setting.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager
from typing import Iterator

KERNEL_LOCK = threading.Lock()
#: batches below this many grasps run their kernels on one thread (no parallel launch)
SERIAL_BELOW = 2_000


@contextmanager
def launch(grasps: int) -> Iterator[None]:
    """Hold :data:`KERNEL_LOCK`, with one numba thread inside when ``grasps < SERIAL_BELOW``."""
    with KERNEL_LOCK:
        if grasps >= SERIAL_BELOW:
            yield
            return
        import numba

        before = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            yield
        finally:
            numba.set_num_threads(before)
