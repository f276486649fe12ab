import json
import os
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from scipy.spatial import cKDTree

from core.axis import Axis
from core.meshio import read_mesh, write_mesh
from core.meshutil import is_watertight, signed_volume
from core.validate import validate_mesh
from devtools import synthetic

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


# ---------------------------------------------------------------- repair


@pytest.fixture(scope="module")
def broken_file(tmp_path_factory):
    rng = np.random.default_rng(6)
    pot = synthetic.make_pot("vase", rng=rng, n_vertices=5000)
    pot = synthetic.random_pose(synthetic.break_pot(pot, fragments=1, size=0.2, rng=rng), rng=rng)
    path = tmp_path_factory.mktemp("repair") / "broken.ply"
    write_mesh(path, pot.V, pot.F)
    return path, pot


def read_closed(path):
    """A mesh read back with coincident vertices merged (STL stores each triangle apart)."""
    V, F = read_mesh(path)
    clean = validate_mesh(V, F)
    return clean.V, clean.F


def test_repair_detects_first_and_writes_every_output(broken_file, tmp_path):
    mesh, pot = broken_file
    out, fill, piece, svg, report = (tmp_path / name for name in (
        "repaired.ply", "fill.obj", "piece.stl", "profile.svg", "report.json"))
    proc = run("repair", mesh, "--out", out, "--fill-out", fill, "--piece-out", piece,
               "--profile-svg", svg, "--json", report, "--seed", 1)
    assert proc.returncode == 0, proc.stderr
    assert "auto repair" in proc.stderr.splitlines()[-1]  # the default mode
    _, F = read_mesh(out)
    _, fill_F = read_mesh(fill)
    # The repaired mesh is the original bridged to the fill (the generated pot is a closed
    # solid, so one closed surface once the break is bridged all round).
    assert len(fill_F) > 100 and len(F) > len(pot.F)
    assert is_watertight(F)
    piece_V, piece_F = read_closed(piece)
    assert is_watertight(piece_F) and signed_volume(piece_V, piece_F) > 0
    root = ElementTree.parse(svg).getroot()
    assert root.tag.endswith("svg") and len(list(root.iter())) > 5
    doc = json.loads(report.read_text())
    assert doc["mode"] == "auto" and doc["meshes"]["fill"]["faces"] == len(fill_F)
    assert Axis.from_dict(doc["axis"]).angle_to(pot.axis) < 2
    assert doc["coverage"]["after"] > doc["coverage"]["before"]


def test_repair_from_detect_json_and_support(broken_file, tmp_path):
    mesh, pot = broken_file
    axis_json, support = tmp_path / "axis.json", tmp_path / "support.npy"
    assert run("detect", mesh, "--json", axis_json, "--support-npy", support,
               "--quiet").returncode == 0
    out, piece = tmp_path / "revolved.ply", tmp_path / "piece.stl"
    proc = run("repair", mesh, "--out", out, "--piece-out", piece, "--axis-json", axis_json,
               "--support-npy", support, "--mode", "revolve", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert is_watertight(read_closed(piece)[1])
    # Without the support file, the support is recomputed for the JSON's axis.
    proc = run("repair", mesh, "--out", out, "--axis-json", axis_json, "--mode", "revolve",
               "--quiet")
    assert proc.returncode == 0, proc.stderr
    # The output is the original followed by the checked fill cut from the revolved solid
    # (around the detected axis): in the half-plane of (height, radius) it lies on the
    # section the pot, a surface of revolution, shows at every angle.
    V, _ = read_mesh(out)
    axis = Axis.from_dict(json.loads(axis_json.read_text())["axis"])
    assert axis.angle_to(pot.axis) < 2
    fill = V[len(pot.V):]
    assert len(fill) > 500

    def half_plane(X):
        return np.column_stack([(X - axis.point) @ axis.direction, axis.distance_to_points(X)])

    off_section, _ = cKDTree(half_plane(pot.V)).query(half_plane(fill))
    height = np.ptp((pot.V - axis.point) @ axis.direction)
    assert np.quantile(off_section, 0.95) < 0.01 * height, np.quantile(off_section, 0.95) / height


def test_repair_without_an_axis_exits_0_and_writes_nothing(broken_file, tmp_path):
    mesh, _ = broken_file
    none = tmp_path / "none.json"
    none.write_text(json.dumps({"axis": None, "reason": "no consistent circles"}))
    out = tmp_path / "repaired.ply"
    proc = run("repair", mesh, "--out", out, "--axis-json", none, "--fill-out",
               tmp_path / "fill.ply")
    assert proc.returncode == 0
    assert "no axis" in proc.stderr and "no consistent circles" in proc.stderr
    assert list(tmp_path.iterdir()) == [none]


@pytest.mark.parametrize("extra, words", [
    (["--out", "repaired.xyz"], "--out"),
    (["--out", "r.ply", "--piece-out", "p.step"], "--piece-out"),
    (["--out", "r.ply", "--axis-json", "bad.json"], "not valid JSON"),
    (["--out", "r.ply", "--axis-json", "empty.json"], "no 'axis'"),
    (["--out", "r.ply", "--axis-json", "axis.json", "--support-npy", "short.npy"], "values"),
    (["--out", "r.ply", "--support-npy", "short.npy"], "needs --axis-json"),
    (["--out", "r.ply", "--mode", "mirror"], "invalid choice"),
    ([], "--out"),
])
def test_repair_bad_input_exits_2(broken_file, tmp_path, extra, words):
    mesh, pot = broken_file
    (tmp_path / "bad.json").write_text("{")
    (tmp_path / "empty.json").write_text("{}")
    (tmp_path / "axis.json").write_text(json.dumps({"axis": pot.axis.to_dict()}))
    np.save(tmp_path / "short.npy", np.ones(10))
    proc = subprocess.run([sys.executable, "-m", "core", "repair", str(mesh), *extra],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 2
    assert words in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "r.ply").exists()


def test_repair_of_an_unreadable_mesh_exits_2(tmp_path):
    proc = run("repair", tmp_path / "missing.ply", "--out", tmp_path / "r.ply")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:")
