"""Ctrl-C is not lost when it lands in a finaliser (as happens while numba compiles a kernel)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# A command whose first interrupt is raised inside a __del__ (Python prints "Exception ignored" and drops
# it), which then works for 20 s unless interrupted again.
SCRIPT = textwrap.dedent("""
    import argparse, os, signal, sys, time
    from graspopt import cli

    class Finaliser:
        def __del__(self):
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(100000):      # the interrupt is raised here, inside the finaliser
                pass

    def work(args):
        Finaliser()
        start = time.monotonic()
        while time.monotonic() - start < 20:
            time.sleep(0.01)
        print("finished")
        return 0

    def parser():
        p = argparse.ArgumentParser()
        p.set_defaults(func=work)
        return p

    cli.build_parser = parser
    sys.exit(cli.main([]))
""")


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX interval timers")
def test_an_interrupt_swallowed_by_a_finaliser_still_stops_the_command(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    start = time.monotonic()
    r = subprocess.run([sys.executable, "-c", SCRIPT], cwd=tmp_path, capture_output=True, text=True, timeout=60,
                       env=env)
    elapsed = time.monotonic() - start
    assert "Exception ignored" in r.stderr     # the first interrupt really was swallowed
    assert r.returncode == 130 and "finished" not in r.stdout, (r.returncode, r.stdout, r.stderr)
    assert r.stderr.strip().splitlines()[-1] == "graspopt: interrupted"
    assert elapsed < 15


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX interval timers")
def test_outside_the_command_interrupts_are_left_alone():
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        pytest.skip("signal handlers belong to the main thread")

    from graspopt._interrupt import interrupts_repeat

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGALRM)
    with interrupts_repeat():
        assert signal.getsignal(signal.SIGINT) is not before[0]
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGALRM)) == before
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
