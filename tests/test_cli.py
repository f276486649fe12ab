import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.meshio import write_mesh

ROOT = Path(__file__).resolve().parents[1]


def run(*args):
    return subprocess.run([sys.executable, "-m", "core", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def pot_file(tmp_path_factory, half_pot):
    path = tmp_path_factory.mktemp("cli") / "pot.ply"
    write_mesh(path, half_pot.V, half_pot.F)
    return path


def test_detect_writes_json_and_support(pot_file, half_pot, tmp_path):
    out, npy = tmp_path / "axis.json", tmp_path / "support.npy"
    proc = run("detect", pot_file, "--json", out, "--support-npy", npy, "--seed", 3)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    direction = np.array(doc["axis"]["direction"])
    assert np.degrees(np.arccos(min(1, abs(direction @ half_pot.axis.direction)))) < 2
    support = np.load(npy)
    assert support.shape == (doc["mesh"]["vertices"],) and support.dtype == np.float64
    assert doc["parameters"]["seed"] == 3


def test_stdout_when_no_json(pot_file):
    proc = run("detect", pot_file, "--quiet")
    assert proc.returncode == 0
    assert json.loads(proc.stdout)["axis"] is not None
    assert proc.stderr == ""


@pytest.mark.parametrize("content, suffix", [(None, ".ply"), ("not a mesh", ".off"),
                                             ("v 0 0 0\nv 1 0 0\n", ".obj"), ("x", ".xyz")])
def test_bad_input_exits_2_with_one_line(tmp_path, content, suffix):
    path = tmp_path / f"input{suffix}"
    if content is not None:
        path.write_text(content)
    proc = run("detect", path, "--quiet")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:")
    assert "Traceback" not in proc.stderr


def test_usage_errors_exit_2():
    assert run("detect").returncode == 2
    assert run("frobnicate", "x").returncode == 2
