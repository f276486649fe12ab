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


def test_a_fractured_thin_walled_scan_keeps_its_fill_when_stitched_exactly():
    """A coarse real scan whose wall is thinner than its edges (container_sb9: edges 0.027,
    wall 0.006 of the diagonal), one fragment broken out exactly, with the intact scan's own
    missing surface as the fill: the exact union must enclose what original and fill enclose
    side by side. It used to enclose only the original (the voxel was sized for the whole
    vessel's box and the band of voxels evaluated one by one had gaps between the samples
    of long triangles)."""
    from core.completion import CompletionReference
    from core.frame import UnitFrame
    from core.stitch import is_closed_manifold, stitch_fill
    from devtools.synthetic import fracture_pot

    intact = scan("container_sb9")
    intact = Pot(V=UnitFrame(intact.V, intact.F).to_unit(intact.V), F=intact.F,
                 axis=intact.axis, handle=intact.handle)
    broken = fracture_pot(intact, 1, 0.12, rng=4)
    assert is_closed_manifold(broken.F)
    # The fill: the intact scan's triangles that the broken scan no longer has.
    gone = igl.point_mesh_squared_distance(intact.V[intact.F].mean(axis=1), broken.V,
                                           broken.F)[0] > 1e-8
    used, fill_F = np.unique(intact.F[gone], return_inverse=True)
    fill_V, fill_F = intact.V[used], fill_F.reshape(-1, 3)
    reference = CompletionReference(intact.V, intact.F, n_points=100_000, rng=0)
    e_input = reference.score(broken.V, broken.F)
    e_side_by_side = reference.score(np.vstack([broken.V, fill_V]),
                                     np.vstack([broken.F, fill_F + len(broken.V)]))
    assert e_side_by_side > e_input + 0.04
    (SV, SF), _, route, _ = stitch_fill(broken.V, broken.F, fill_V, fill_F, voxel=0.002,
                                        want_piece=False)
    assert route == "boolean" and is_closed_manifold(SF)
    e_stitched = reference.score(SV, SF)
    assert e_stitched - e_input > 0.8 * (e_side_by_side - e_input), (e_input, e_stitched)


def test_every_scan_is_a_closed_solid_once_its_fins_are_dropped():
    """13 of the scans carry one fin (a sliver hanging by one edge, left by merging a seam),
    which made them non-manifold, so that a repair left its fill beside them unstitched.
    Cleaning drops the fin and nothing else."""
    from core.stitch import is_closed_manifold
    from core.validate import validate_mesh

    with_fin = 0
    for record in index()["scans"]:
        V, F = igl.read_triangle_mesh(str(DATA / record["file"]))
        clean = validate_mesh(V, F)
        assert is_closed_manifold(clean.F), record["file"]
        if not is_closed_manifold(F):
            with_fin += 1
            assert len(clean.F) == len(F) - 1, record["file"]
            assert any("fin" in note for note in clean.notes)
    assert with_fin == 13


def test_same_seed_same_answer_on_a_teapot_quarter():
    # The benchmark's 25 % teapot cut: its inner wall had too few points for
    # a profile of its own, and their residuals were left unset, so the same
    # seed gave other axes (and once a refusal) from one call to the next.
    records = load_index(DATA)[0]
    si = next(i for i, r in enumerate(records) if r["file"] == "teapot_white.ply")
    posed, _ = make_case(scan("teapot_white"), 0.25, np.random.default_rng([0, si, 2]))
    runs = [detect_axis(posed.V, posed.F, rng=7) for _ in range(3)]
    assert runs[0].axis is not None
    for run in runs[1:]:
        assert np.array_equal(run.axis.direction, runs[0].axis.direction)
        assert np.array_equal(run.axis.point, runs[0].axis.point)
        assert run.uncertainty == runs[0].uncertainty


@pytest.mark.parametrize("stem, damage", [("mug_classic_blue", "fractured"),
                                          ("pitcher_white", "chunk")])
def test_a_profile_that_took_a_handle_root_for_wall_adds_no_skin_beside_the_wall(stem, damage):
    """Cases of benchmarks/real_repair.py as it seeded them then (by the scan's place in the
    default subset, not yet in the whole collection; the axis and support detected on the
    broken scan) that scored below their input in revolve mode: the mug lost a fragment
    of its handle, yet the profile, which took the handle's root for wall, added a ring
    all round at 0.26-0.34 of the height, 0.01-0.02 of the diagonal off the surviving
    wall (E 0.961 against 0.979 for the input); the pitcher's fill stood beside its wall
    likewise (0.915 against 0.916). The fill check drops fill that has the input's wall
    within the wall thickness along its normal, facing the same way."""
    from benchmarks.completion import detected_axis
    from benchmarks.real_repair import DAMAGE, DEFAULT_SCANS
    from core.completion import CompletionReference
    from core.repair import repair
    from core.validate import validate_mesh

    records = [r for r in index()["scans"] if Path(r["file"]).stem in DEFAULT_SCANS]
    position = [Path(r["file"]).stem for r in records].index(stem)
    intact = scan(stem)
    if damage == "fractured":
        clean = validate_mesh(intact.V, intact.F)
        intact = Pot(V=clean.V, F=clean.F, axis=intact.axis,
                     handle=np.zeros(len(clean.V), dtype=bool), name=stem)
    case_seed = 10 * position + list(DAMAGE).index(damage) + 1
    broken = DAMAGE[damage][1](intact, case_seed)
    axis, support = detected_axis(broken, case_seed)
    result = repair(broken.V, broken.F, axis, support, mode="revolve", rng=case_seed)
    reference = CompletionReference(intact.V, intact.F, n_points=200_000, rng=0)
    e_input = reference.score(broken.V, broken.F)
    assert reference.score(*result.repaired) >= e_input - 1e-4
    assert any("doubles wall" in note for note in result.notes), result.notes


def _assert_cut_base_repairs_keep_the_input(stem, height, check, seed=0):
    """A scan with its bottom cut off at `height` of its height (benchmarks/base_inference.py,
    true axis): revolve and auto score at least the input, and the fill check's `check` acted."""
    from benchmarks.base_inference import base_up_direction, cut_bottom
    from core.completion import CompletionReference
    from core.repair import Repairer
    from core.support import symmetric_support

    intact = scan(stem)
    up = base_up_direction(intact.V, intact.axis)
    V, F = cut_bottom(intact.V, intact.F, intact.axis.point, up, height)
    reference = CompletionReference(intact.V, intact.F, n_points=100_000, rng=seed)
    e_input = reference.score(V, F)
    repairer = Repairer(V, F, intact.axis, symmetric_support(V, intact.axis, F=F).mask)
    for mode in ("revolve", "auto"):
        result = repairer.run(mode=mode, rng=seed)
        assert reference.score(*result.repaired) >= e_input, mode
        assert any(check in note for note in result.notes), result.notes


def test_a_jug_whose_lip_height_varies_gets_no_lip_where_its_own_is_lower():
    """The pitcher's lip lies at 0.92-1.00 of its height depending on the angle; the
    profile, the union over angles, carries the highest lip all round, so the revolved
    fill added a band above the lower lip (benchmarks/base_inference.py, bottom cut at
    0.15 of the height, true axis: E 0.805 in revolve mode against 0.816 for the input).
    The fill check drops fill in front of the input's intact surface."""
    _assert_cut_base_repairs_keep_the_input("pitcher_white", 0.15, "beyond intact end")


@pytest.mark.parametrize("stem", ["pitcher_white", "ramekin_white"])
def test_fill_that_turns_the_input_inside_outside_is_dropped(stem):
    """benchmarks/base_inference.py, bottom cut at 0.07 of the height, true axis: the
    pitcher's cut floor and the ramekin's cut-off plate leave a region that the open input
    holds barely inside (winding number 0.51-0.6); a revolved ring at the cut, facing the
    axis, turned it outside (the pitcher: won back -0.15 in every mode, the ramekin -0.01).
    The fill check drops fill parts that take more of the input's inside than they add."""
    _assert_cut_base_repairs_keep_the_input(stem, 0.07, "hollows input")


def test_a_fill_part_that_adds_about_what_it_takes_is_dropped():
    """benchmarks/base_inference.py, seed 1: the plate's foot ring cut at 0.07 of its height.
    The fill's parts at the cut foot took about as much of the plate's thin floor as they
    enclosed; one was kept on its share of the credit (E below the input's by 0.001). A kept
    part that does not add more than it takes, beyond the count's noise, is dropped."""
    _assert_cut_base_repairs_keep_the_input("plant_plate_s11", 0.07, "hollows input", seed=1)


def test_a_lip_sherd_at_the_top_of_the_section_is_bridged_to_the_body():
    """The dog bowl with its band from 0.65 of the height lost, a quarter of the lip left:
    the bridge to the lip sherd read the sherd's wall end on rows above the top of the
    section's image (an IndexError). It reads the rows the image has."""
    from core.profile import extract_profile
    from core.support import symmetric_support
    from core.validate import validate_mesh
    from devtools.synthetic import break_band

    intact = scan("dog_bowl_ceramic")
    broken = break_band(intact, 0.65, 1.05, fragment=0.25, rng=1)
    clean = validate_mesh(broken.V, broken.F)
    mask = symmetric_support(clean.V, intact.axis, F=clean.F).mask
    profile = extract_profile(clean.V, clean.F, intact.axis, mask, rng=0, validated=True)
    heights = (clean.V - intact.axis.point) @ intact.axis.direction
    assert profile.height_range[1] > heights.max() - profile.wall_thickness
    assert any("bridged a gap" in note for note in profile.notes)


@pytest.mark.parametrize("damage", ["chunk", "rim + lip sherd", "fractured"])
def test_a_pitcher_gets_no_lip_above_its_spout_or_handle_root(damage):
    """Cases of benchmarks/real_repair.py (its seeds, the axis and support detected on the
    broken scan). The profile carries the pitcher's highest lip all round; above the spout
    and the handle's root, which are off the support, it revolved small lip parts in front
    of the input's surface (chunk: E 0.9944-0.9959 against 0.9962 for the input), and below
    a rim lost all round a ring facing the axis turned the barely-inside region across the
    cut outside (0.794 against 0.805). Broken closed (a fragment subtracted exactly), the
    scan has no border to tell its breaks by, and the lip went all round its rim in auto
    and revolve mode (0.9450 and 0.9328 against 0.9452): its breaks are told by their
    creases. Every mode now scores at least its input."""
    from benchmarks.completion import detected_axis
    from benchmarks.real_repair import DAMAGE
    from benchmarks.real_scans import load_index
    from core.completion import CompletionReference
    from core.repair import Repairer

    stem = "pitcher_white"
    place = [Path(r["file"]).stem for r in load_index()[0]].index(stem)
    intact = scan(stem)
    case_seed = 10 * place + list(DAMAGE).index(damage) + 1
    broken = DAMAGE[damage][1](intact, case_seed)
    axis, support = detected_axis(broken, case_seed)
    repairer = Repairer(broken.V, broken.F, axis, support)
    reference = CompletionReference(intact.V, intact.F, n_points=200_000, rng=0)
    e_input = reference.score(broken.V, broken.F)
    for mode in ("auto", "rotate", "revolve"):
        result = repairer.run(mode=mode, rng=case_seed)
        assert reference.score(*result.repaired) >= e_input, mode


def test_a_lip_sherd_facing_the_body_across_the_air_is_not_measured_as_one_wall():
    """benchmarks/real_repair.py's rim + lip sherd break of saucer_s17_mocha (its seed, the
    axis and support detected on the broken scan). Seen from one side only, the sherd took
    the wall thickness measured nearest to it, which spanned the air between the sherd
    and the body (11.8 times the median), and the revolved slab scored E 0.365 against
    0.858 for the input in auto and revolve mode. A local thickness over twice the median
    is not a wall's: the median is kept."""
    from benchmarks.completion import detected_axis
    from benchmarks.real_repair import DAMAGE
    from core.completion import CompletionReference
    from core.repair import Repairer

    place = [Path(r["file"]).stem for r in index()["scans"]].index("saucer_s17_mocha")
    intact = scan("saucer_s17_mocha")
    case_seed = 10 * place + list(DAMAGE).index("rim + lip sherd") + 1
    broken = DAMAGE["rim + lip sherd"][1](intact, case_seed)
    axis, support = detected_axis(broken, case_seed)
    reference = CompletionReference(intact.V, intact.F, n_points=200_000, rng=0)
    e_input = reference.score(broken.V, broken.F)
    repairer = Repairer(broken.V, broken.F, axis, support)
    for mode in ("revolve", "auto"):
        result = repairer.run(mode=mode, rng=case_seed, stitch=False)
        assert reference.score(*result.repaired) >= e_input, mode
