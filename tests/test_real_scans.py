"""Regression tests on public real scans of ceramic vessels (benchmarks/data/real/).

Each case asserts the detected axis within 2 deg and 1 % of the diagonal of
the scan's reference axis (how the references were made: the README beside
the scans). The flower pot is the scan that issue 8 reports refused with a
NaN message; the others are a whole handled vessel, a half and a
low-resolution vessel, posed at random as a user's scan would be.
"""

import json
import sys
from pathlib import Path

import fast_simplification
import igl
import numpy as np
import pytest

from benchmarks.real_scans import load_index, make_case
from core.axis import Axis
from core.detect import MAX_PIECE_ANGLE_SD, MAX_PIECE_SPREAD, detect_axis
from core.normal_line_fit import normal_line_axis_mesh
from devtools.synthetic import Pot, break_pot, cut_pot, random_pose

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "benchmarks" / "data" / "real"
SHARED_FLOWER_POT = ROOT.parent / "shared" / "data" / "real" / "flower_pot_posed.ply"
# The reference given with the scan (README beside it).
FLOWER_POT_AXIS = Axis([-0.70371, -0.70928, 0.04132], [0.29717, -0.48005, 0.55256])
ANGLE_TOL = 2.0  # degrees
OFFSET_TOL = 0.01  # fraction of the diagonal

sys.path.insert(0, str(ROOT / "scripts"))
from make_real_scans import MAX_REVOLUTION_RESIDUAL, rotational_residual  # noqa: E402


def index():
    return json.loads((DATA / "scans.json").read_text())


def scan(stem):
    """The scan `stem` of the collection as a Pot with its reference axis."""
    record = next(r for r in index()["scans"] if r["file"] == f"{stem}.ply")
    V, F = igl.read_triangle_mesh(str(DATA / record["file"]))
    return Pot(V=V, F=F, axis=Axis.from_dict(record["axis"]),
               handle=np.zeros(len(V), dtype=bool), name=stem)


def assert_axis_close(axis, truth, V):
    assert axis is not None
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    angle = axis.angle_to(truth)
    offset = axis.offset_to(truth, V.mean(axis=0)) / diag
    assert angle < ANGLE_TOL and offset < OFFSET_TOL, f"{angle:.2f} deg, {100 * offset:.2f} %"


@pytest.fixture(scope="module")
def flower_pot():
    """The flower pot of issue 8: the shared copy where CI has it, else the repository's."""
    own = DATA / "flower_pot_posed.ply"
    if SHARED_FLOWER_POT.is_file():
        assert SHARED_FLOWER_POT.read_bytes() == own.read_bytes()
    V, F = igl.read_triangle_mesh(str(own))
    return V, F


def test_collection_is_documented_and_its_references_are_axes_of_revolution():
    doc = index()
    assert doc["source"]["licence"] == "CC BY 4.0" and doc["source"]["attribution"]
    assert len(doc["source"]["commit"]) == 40
    readme = (DATA / "README.md").read_text()
    scans = doc["scans"]
    assert len(scans) >= 30
    rng = np.random.default_rng(0)
    for record in scans:
        assert record["source_name"] in readme and record["file"] in readme
        V, F = igl.read_triangle_mesh(str(DATA / record["file"]))
        assert len(V) == record["vertices"] and len(F) == record["faces"]
        axis = Axis.from_dict(record["axis"])
        sample = V[rng.choice(len(V), 300, replace=False)]
        diag = np.linalg.norm(np.ptp(V, axis=0))
        residual = np.median(rotational_residual(V, F, axis, sample)) / diag
        assert residual < MAX_REVOLUTION_RESIDUAL, record["file"]
        # A tilted axis must not pass: the check can fail.
        tilted = Axis(axis.direction + 0.1 * np.cross(axis.direction, [0.6, 0.8, 0.0]),
                      axis.point)
        assert np.median(rotational_residual(V, F, tilted, sample)) / diag > 2 * residual


def test_flower_pot_reference_explains_the_scan(flower_pot):
    V, F = flower_pot
    diag = np.linalg.norm(np.ptp(V, axis=0))
    assert np.median(rotational_residual(V, F, FLOWER_POT_AXIS)) / diag < 0.001


def test_flower_pot_normal_line_fit(flower_pot):
    V, F = flower_pot
    assert_axis_close(normal_line_axis_mesh(V, F, rng=0), FLOWER_POT_AXIS, V)


def test_flower_pot_detect(flower_pot):
    V, F = flower_pot
    assert_axis_close(detect_axis(V, F, rng=0).axis, FLOWER_POT_AXIS, V)


def test_flower_pot_detect_paper(flower_pot):
    V, F = flower_pot
    assert_axis_close(detect_axis(V, F, method="paper", rng=0).axis, FLOWER_POT_AXIS, V)


def test_whole_mug_with_handle_posed():
    pot = random_pose(scan("mug_classic_blue"), rng=1)
    assert_axis_close(detect_axis(pot.V, pot.F, rng=0).axis, pot.axis, pot.V)


def test_quarter_of_a_handled_mug_gets_its_axis():
    # The benchmark's 25 % cut of the mug (real_scans.py, seed 0), which the
    # piece jackknife refused at 2.2 deg while the axis was 1.7 deg off: a
    # handle root inside the support and the start's pull counted per patch.
    records = load_index(DATA)[0]
    si = next(i for i, r in enumerate(records) if r["file"] == "mug_classic_blue.ply")
    posed, kept = make_case(scan("mug_classic_blue"), 0.25, np.random.default_rng([0, si, 2]))
    assert 0.2 < kept < 0.3
    result = detect_axis(posed.V, posed.F, rng=np.random.default_rng([0, si, 2, 1]))
    assert_axis_close(result.axis, posed.axis, posed.V)
    diag = float(np.linalg.norm(np.ptp(posed.V, axis=0)))
    assert result.uncertainty["angle_deg"] < MAX_PIECE_ANGLE_SD
    assert result.uncertainty["offset"] < MAX_PIECE_SPREAD * diag


def test_half_urn_posed():
    rng = np.random.default_rng(5)
    pot = break_pot(cut_pot(scan("urn_natural"), keep=0.51, rng=rng), size=0.08, rng=rng)
    pot = random_pose(pot, rng=rng)
    assert_axis_close(detect_axis(pot.V, pot.F, rng=0).axis, pot.axis, pot.V)


def test_low_resolution_plate_posed():
    pot = random_pose(scan("salad_plate_turquoise"), rng=2)
    assert len(pot.V) < 1500
    assert_axis_close(detect_axis(pot.V, pot.F, rng=0).axis, pot.axis, pot.V)


def test_flower_pot_decimated_to_1500_vertices_posed():
    pot = scan("container_sb9")
    V, F = fast_simplification.simplify(pot.V.astype(np.float32), pot.F.astype(np.int32),
                                        target_reduction=1 - 1500 / len(pot.V))
    pot = random_pose(Pot(V=V.astype(float), F=F.astype(np.int64), axis=pot.axis,
                          handle=np.zeros(len(V), dtype=bool)), rng=3)
    assert 1400 <= len(pot.V) <= 1600
    assert_axis_close(detect_axis(pot.V, pot.F, rng=0).axis, pot.axis, pot.V)
