"""Ctrl-C that is not lost: the ``graspopt`` command's interrupt handling.

Python raises ``KeyboardInterrupt`` wherever the main thread happens to be when SIGINT arrives.  If that
is a finaliser (``__del__``, a weakref callback: numba's compiler and llvmlite run many of them while a
kernel compiles on first use), the interpreter prints "Exception ignored in ..." and the interrupt is
gone: the command would run on and exit 0.  :func:`interrupts_repeat` therefore remembers a Ctrl-C and,
on POSIX, raises ``KeyboardInterrupt`` again every :data:`REPEAT_SECONDS` until one reaches the command's
own handler (not while an interrupt is already being handled, so cleanup code runs undisturbed).
Elsewhere, and off the main thread, it leaves Python's default handling alone.
"""

from __future__ import annotations

import signal
import sys
import threading
from contextlib import contextmanager
from typing import Any, Iterator

#: seconds between repeated interrupts after a Ctrl-C that no handler has taken yet
REPEAT_SECONDS = 0.1


def _handling_interrupt() -> bool:
    return isinstance(sys.exc_info()[1], KeyboardInterrupt)


@contextmanager
def interrupts_repeat() -> Iterator[None]:
    """Within the block, a Ctrl-C keeps raising ``KeyboardInterrupt`` until it leaves the block."""
    if not hasattr(signal, "setitimer") or threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = False

    def on_sigint(signum: int, frame: Any) -> None:
        nonlocal pending
        pending = True
        signal.setitimer(signal.ITIMER_REAL, REPEAT_SECONDS)
        raise KeyboardInterrupt

    def on_alarm(signum: int, frame: Any) -> None:
        if not pending:
            return
        signal.setitimer(signal.ITIMER_REAL, REPEAT_SECONDS)
        if not _handling_interrupt():
            raise KeyboardInterrupt

    old_int = signal.signal(signal.SIGINT, on_sigint)
    old_alarm = signal.signal(signal.SIGALRM, on_alarm)
    try:
        yield
    finally:
        pending = False
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old_alarm)
        signal.signal(signal.SIGINT, old_int)
