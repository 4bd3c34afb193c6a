"""Every snippet of the README runs: the Python blocks, and the ``graspopt`` command lines of the bash blocks.

They run in a fresh folder (so written files land there), with the built-in bottle mesh copied in as
``bottle.obj`` for the command lines.  Blocks that need an extra are skipped when it is missing.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import graspopt as go
from graspopt._optional import available

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```(python|bash)\n(.*?)```", README, re.S)
PYTHON = [code for lang, code in BLOCKS if lang == "python"]
COMMANDS = [line.split("#")[0].strip() for lang, code in BLOCKS if lang == "bash"
            for line in code.splitlines() if line.startswith("graspopt ")]


def _needs(code: str) -> list[str]:
    need = []
    if "synthesize_antipodal" in code or (("synthesize" in code or "graspopt label" in code)
                                          and "--fingers" not in code):
        need.append("fcl")
    if "viz." in code or "--plot" in code or "graspopt demo" in code:
        need.append("matplotlib")
    if "graspopt.sim" in code:
        need.append("mujoco")
    return [m for m in need if not available(m)]


def test_the_readme_starts_with_the_two_setup_commands():
    first = BLOCKS[0]
    lines = first[1].strip().splitlines()
    assert first[0] == "bash" and len(lines) == 2
    assert lines[0].startswith("python3 -m pip install") and lines[0].endswith("&& graspopt demo")
    install, run = lines[1].split(" && ")
    assert install == 'python3 -m pip install ".[all,test]"' and run.startswith("python3 -m pytest -q")
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert 'python3 -m pip install --quiet ".[all,test]"' in ci and run in ci   # CI runs this very command


def test_there_are_snippets():
    assert len(PYTHON) >= 4 and len(COMMANDS) >= 4


@pytest.mark.parametrize("code", PYTHON, ids=[f"python-{i}" for i in range(len(PYTHON))])
def test_python_snippet_runs(code, tmp_path, monkeypatch):
    missing = _needs(code)
    if missing:
        pytest.skip(f"needs {', '.join(missing)}")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {"__name__": "readme"})


@pytest.mark.parametrize("command", COMMANDS, ids=[f"cli-{i}" for i in range(len(COMMANDS))])
def test_command_line_runs(command, tmp_path):
    missing = _needs(command)
    if missing:
        pytest.skip(f"needs {', '.join(missing)}")
    shutil.copy(go.examples.bottle_mesh(), tmp_path / "bottle.obj")
    args = shlex.split(command)[1:]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    r = subprocess.run([sys.executable, "-m", "graspopt", *args, *(["--quiet"] if args[0] == "synthesize" else [])],
                       cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr
    for token in args:
        if token.endswith((".json", ".png")):
            assert (tmp_path / token).stat().st_size > 0
