"""The ``graspopt`` command: help, version, user errors in one line (exit 2), Ctrl-C (exit 130), the demo."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import graspopt as go
from graspopt.cli import build_parser, main
from needs import FCL, MATPLOTLIB

ROOT = Path(__file__).resolve().parents[1]
MESH = ROOT / "graspopt" / "data" / "meshes" / "tm_fuze.obj"


def _run(args, cwd, timeout=300):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    return subprocess.run([sys.executable, "-m", "graspopt", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"graspopt {go.__version__}"


def test_solve_prints_the_installed_problem_format(capsys):
    assert main(["solve", "--format"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("# Problem files: `graspopt.problem/1`") and "[[contacts]]" in text


def test_bare_command_prints_help_and_writes_nothing(tmp_path):
    r = _run([], tmp_path)
    assert r.returncode == 0 and "usage: graspopt" in r.stdout and "demo" in r.stdout
    assert list(tmp_path.iterdir()) == []


def test_every_option_with_a_default_shows_it():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, p in sub.choices.items():
        text = p.format_help()
        for action in p._actions:
            if not action.option_strings or action.help == "show this help message and exit":
                continue
            assert action.help, f"{name} {action.option_strings[0]} has no help"
            if action.default not in (None, False):
                assert "default" in p._get_formatter()._get_help_string(action) % {"default": action.default}, \
                    f"{name} {action.option_strings[0]}: no default in its help"
        assert "(default: 0)" in text or name in ("demo", "solve")   # --seed and --min-width show 0 too
    synth = sub.choices["synthesize"].format_help()
    for needle in ("--min-width", "--top-k", "--seed", "--objective", "epsilon", "(default: margin)"):
        assert needle in synth


@pytest.mark.parametrize("args, needle", [
    (["synthesize", "missing.obj"], "mesh: no such file"),
    (["synthesize", "garbage.obj"], "garbage.obj"),
    (["synthesize", str(MESH), "--out", "nodir/x.json"], "--out: folder"),
    (["synthesize", str(MESH), "--out", "adir"], "--out: 'adir' is a folder"),
    (["synthesize", str(MESH), "--plot", "nodir/x.png"], "--plot: folder"),
    (["synthesize", str(MESH), "--mu", "high"], "--mu: expected a number"),
    (["synthesize", str(MESH), "--top-k", "0"], "--top-k: expected a positive integer"),
    (["synthesize", str(MESH), "--fingers", "3", "--objective", "clearance"], "--objective"),
    (["synthesize", str(MESH), "--support-plane", "1,2"], "--support-plane"),
    (["synthesize", str(MESH), "--approach-cone", "0,0,-1"], "--approach-cone"),
    (["synthesize", str(MESH), "--units", "furlong"], "--units"),
    (["solve", "bad.toml"], "bad.toml:"),
    (["solve", "missing.toml"], "no such problem file"),
    (["solve"], "FILE: give one or more problem files"),
    (["solve", "bad.toml", "--out", "nodir/r.json"], "--out: folder"),
    (["demo", "--out-dir", "afile"], "--out-dir"),
    (["demo", "--json", "nodir/t.json"], "--json: folder"),
    (["demo", "--backend", "nosuch"], "backend"),
    (["nosuch"], "invalid choice"),
])
def test_user_errors_exit_2_with_one_line(tmp_path, args, needle):
    (tmp_path / "garbage.obj").write_text("not a mesh\n")
    (tmp_path / "bad.toml").write_text("x = [\n")
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    r = _run(args, tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.rglob("*")) == before      # nothing written, no stray temp file


def test_ctrl_c_exits_130_and_leaves_no_partial_file(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    # exact-epsilon objective: hundreds of evaluations of a few milliseconds each, seconds in all
    p = subprocess.Popen([sys.executable, "-m", "graspopt", "synthesize", str(MESH), "--fingers", "4",
                          "--objective", "epsilon", "--top-k", "10", "--out", "hands.json"], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    os.set_blocking(p.stderr.fileno(), False)
    seen = b""
    deadline = time.monotonic() + 120
    while b"multi-finger" not in seen and time.monotonic() < deadline:   # the progress bar: work has begun
        time.sleep(0.05)
        seen += p.stderr.read() or b""
    assert b"multi-finger" in seen, "synthesis never started"
    time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    last = (seen + err).decode().replace("\r", "\n").strip().splitlines()[-1]
    assert last == "graspopt: interrupted" and b"Traceback" not in seen + err
    assert list(tmp_path.iterdir()) == []


@FCL
@MATPLOTLIB
def test_demo_runs_with_no_arguments(tmp_path):
    r = _run(["demo"], tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "graspopt_demo"
    assert sorted(p.name for p in out.iterdir()) == ["grasps.json", "grasps.png", "hands.json", "hands.png"]
    data = json.loads((out / "grasps.json").read_text())
    assert len(data["grasps"]) == 10 and data["parameters"]["support_plane"] is not None
    zmin = min(v for v in [g["pose"][2][3] for g in data["grasps"]])
    assert zmin > 0.02          # no grasp closes around the bottle's base from below the table
    assert "3 point fingers, equator" in r.stdout and "Traceback" not in r.stderr


def test_demo_on_the_core_install_skips_what_needs_extras(tmp_path, monkeypatch, capsys):
    import graspopt._optional as opt

    real = opt.available
    monkeypatch.setattr(opt, "available", lambda m: False if m in ("fcl", "matplotlib") else real(m))
    assert main(["demo", "--out-dir", str(tmp_path / "d")]) == 0
    text = capsys.readouterr().out
    assert 'pip install "graspopt[synthesis]"' in text and 'pip install "graspopt[viz]"' in text
    assert sorted(p.name for p in (tmp_path / "d").iterdir()) == ["hands.json"]
