import igl
import numpy as np
import pytest
from helpers import diagonal

from core.axis import Axis, frame_from_axis
from core.progress import Cancelled
from core.repair_rotate import RotateRepair, repair_rotate
from devtools.synthetic import Pot, make_pot

SECTOR_START, SECTOR_WIDTH = 100.0, 90.0


def angles_about(V, axis):
    """Angle in degrees, in [0, 360), of each point about the axis in its frame."""
    X = (V - axis.point) @ frame_from_axis(axis).T
    return np.degrees(np.mod(np.arctan2(X[:, 2], X[:, 0]), 2 * np.pi))


def in_sector(angle, start, width, margin=0.0):
    return np.mod(angle - (start - margin), 360.0) <= width + 2 * margin


def without_sector(pot, start, width):
    """The pot with every face whose centroid lies in the angular sector removed."""
    centroid_angle = angles_about(pot.V[pot.F].mean(axis=1), pot.axis)
    keep = ~in_sector(centroid_angle, start, width)
    F = pot.F[keep]
    used = np.zeros(len(pot.V), dtype=bool)
    used[F.ravel()] = True
    index = np.cumsum(used) - 1
    return Pot(V=pot.V[used], F=index[F], axis=pot.axis, handle=pot.handle[used],
               name=f"{pot.name}, sector removed"), pot.F[~keep]


@pytest.fixture(scope="module")
def case():
    intact = make_pot("vase", rng=5, n_vertices=5000)
    broken, missing_F = without_sector(intact, SECTOR_START, SECTOR_WIDTH)
    result = repair_rotate(broken.V, broken.F, broken.axis, ~broken.handle)
    return intact, broken, missing_F, result



def test_coverage_choice_fills_the_missing_sector(case):
    _, _, _, result = case
    assert isinstance(result, RotateRepair)
    # Cells cut by the break count as covered, so coverage sees a little less
    # than the removed share, but clearly sees it.
    assert 1 - SECTOR_WIDTH / 360 - 0.03 < result.coverage_before < 1 - 0.5 * SECTOR_WIDTH / 360
    assert result.coverage_after > 0.95
    # The first copy's own gap (where the sector falls after rotating) must
    # miss the sector: rotations in [width, 360 - width] degrees do that.
    first = result.angles[0]
    assert SECTOR_WIDTH <= first <= 360 - SECTOR_WIDTH
    assert len(result.angles) <= 2


def test_fill_lies_on_the_missing_surface(case):
    intact, _, missing_F, result = case
    diag = diagonal(intact.V)
    distance = np.sqrt(igl.point_mesh_squared_distance(result.fill_V, intact.V, intact.F)[0])
    assert np.percentile(distance, 95) < 0.003 * diag
    fill_angle = angles_about(result.fill_V, intact.axis)
    assert in_sector(fill_angle, SECTOR_START, SECTOR_WIDTH, margin=5.0).mean() > 0.97
    # And it covers what was removed: the removed faces lie on the fill.
    removed = intact.V[missing_F].mean(axis=1)
    gap = np.sqrt(igl.point_mesh_squared_distance(removed, result.fill_V, result.fill_F)[0])
    assert (gap < 0.01 * diag).mean() > 0.95
    # Trimmed, not doubled: the fill's area is close to the removed area.
    fill_area = igl.doublearea(result.fill_V, result.fill_F).sum()
    removed_area = igl.doublearea(intact.V, missing_F).sum()
    assert 0.85 < fill_area / removed_area < 1.25


def test_original_is_untouched(case):
    _, broken, _, result = case
    n, m = len(broken.V), len(broken.F)
    assert np.array_equal(result.repaired_V[:n], broken.V)
    assert np.array_equal(result.repaired_F[:m], broken.F)
    assert np.array_equal(result.repaired_V[n:], result.fill_V)
    assert np.array_equal(result.repaired_F[m:], result.fill_F + n)
    assert len(result.fill_copy) == len(result.fill_F)


def test_repaired_mesh_encloses_the_pot(case):
    intact, broken, _, result = case
    rng = np.random.default_rng(0)
    P = rng.uniform(intact.V.min(axis=0), intact.V.max(axis=0), (40000, 3))
    inside = igl.fast_winding_number(intact.V, intact.F, P) > 0.5
    repaired = igl.fast_winding_number(result.repaired_V, result.repaired_F, P) > 0.5
    damaged = igl.fast_winding_number(broken.V, broken.F, P) > 0.5

    def congruence(A):
        return (A & inside).sum() / (A | inside).sum()

    assert congruence(repaired) > 0.95
    assert congruence(repaired) > congruence(damaged) + 0.1


def test_blending_corrects_an_inexact_axis():
    intact = make_pot("vase", rng=6, n_vertices=5000)
    broken, _ = without_sector(intact, 200.0, 100.0)
    diag = diagonal(intact.V)
    tilt = np.radians(1.5)
    axis = Axis([np.sin(tilt), np.cos(tilt), 0.0], [0.004 * diag, 0.0, 0.0])
    errors = {}
    for blend in (True, False):
        result = repair_rotate(broken.V, broken.F, axis, ~broken.handle, blend=blend)
        d = np.sqrt(igl.point_mesh_squared_distance(result.fill_V, intact.V, intact.F)[0])
        errors[blend] = np.median(d)
    assert errors[True] < 0.5 * errors[False]


def test_deterministic_and_input_untouched():
    intact = make_pot("bowl", rng=7, n_vertices=3000)
    broken, _ = without_sector(intact, 30.0, 70.0)
    V, F, mask = broken.V.copy(), broken.F.copy(), ~broken.handle
    first = repair_rotate(broken.V, broken.F, broken.axis, mask, rng=1)
    second = repair_rotate(broken.V, broken.F, broken.axis, mask, rng=1)
    assert np.array_equal(first.fill_V, second.fill_V)
    assert np.array_equal(first.angles, second.angles)
    assert np.array_equal(V, broken.V) and np.array_equal(F, broken.F)
    assert set(first.timings) >= {"setup", "nicp", "trim", "total"}


def test_intact_object_needs_no_copy():
    intact = make_pot("jar", rng=8, n_vertices=3000)
    result = repair_rotate(intact.V, intact.F, intact.axis, ~intact.handle)
    # An intact pot's coverage falls short of 1 only in cells the rim's tight turn leaves empty.
    assert result.coverage_before > 0.95
    assert len(result.fill_F) < 0.02 * len(intact.F)


def test_progress_and_cancel(case):
    _, broken, _, _ = case
    seen = []
    repair_rotate(broken.V, broken.F, broken.axis, ~broken.handle,
                  progress=lambda f, m: seen.append(f))
    assert seen and all(0 <= f <= 1 for f in seen) and seen[-1] == 1.0

    def cancel(fraction, message):
        raise Cancelled

    with pytest.raises(Cancelled):
        repair_rotate(broken.V, broken.F, broken.axis, ~broken.handle, progress=cancel)


def test_bad_input(case):
    _, broken, _, _ = case
    V, F, axis = broken.V, broken.F, broken.axis
    full = np.ones(len(V), dtype=bool)
    with pytest.raises(ValueError, match="empty"):
        repair_rotate(V, F, axis, np.zeros(len(V), dtype=bool))
    with pytest.raises(ValueError, match="one value per vertex"):
        repair_rotate(V, F, axis, full[:-1])
    with pytest.raises(ValueError, match="boolean"):
        repair_rotate(V, F, axis, np.full(len(V), 0.5))
    with pytest.raises(ValueError, match="Axis"):
        repair_rotate(V, F, {"direction": [0, 1, 0], "point": [0, 0, 0]}, full)
    with pytest.raises(ValueError, match="finite"):
        repair_rotate(V, F, Axis([np.nan, 1, 0], [0, 0, 0]), full)
    with pytest.raises(ValueError, match="max_copies must be >= 0"):
        repair_rotate(V, F, axis, full, max_copies=-1)
    with pytest.raises(ValueError, match=r"unknown option.*segments"):
        repair_rotate(V, F, axis, full, segments=24)
    with pytest.raises(ValueError, match="too small"):
        tiny = np.zeros(len(V), dtype=bool)
        tiny[F[:3].ravel()] = True
        repair_rotate(V, F, axis, tiny)
    bad = V.copy()
    bad[0, 1] = np.inf
    with pytest.raises(ValueError, match="NaN or infinite"):
        repair_rotate(bad, F, axis, full)


def test_copies_blend_onto_a_closed_break_without_sliding_onto_its_break_face():
    """A closed broken jar: copies stay on the wall where it turns onto the break face."""
    from core.completion import CompletionReference
    from core.support import symmetric_support
    from devtools.synthetic import fracture_pot

    pot = make_pot("jar", rng=0, n_vertices=6000)
    broken = fracture_pot(pot, 1, 0.15, rng=1)
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    reference = CompletionReference(pot.V, pot.F, n_points=20000, rng=1)
    diag = diagonal(pot.V)
    scores, off_wall = {}, {}
    for crease in (60.0, None):
        # Without the outlier test, which on this fresh break drops those matches too.
        result = repair_rotate(broken.V, broken.F, broken.axis, mask, crease_angle=crease,
                               outlier_factor=None)
        scores[crease] = reference.score(result.repaired_V, result.repaired_F)
        distance = np.sqrt(igl.point_mesh_squared_distance(result.fill_V, pot.V, pot.F)[0])
        off_wall[crease] = np.percentile(distance, 90) / diag
    assert off_wall[60.0] < 0.001
    # Matched to the crease and the break face, the copies were pulled off the wall.
    assert off_wall[None] > 1.5 * off_wall[60.0]
    assert scores[60.0] > scores[None] + 0.002 > reference.score(broken.V, broken.F)


def test_copies_stay_on_the_wall_beside_a_break_worn_round():
    """A closed broken jar whose break edges are worn round: no crease tells the break.

    The copies already lie on the wall; matched to the rounded edge, which falls
    away from it, they were pulled off. The outlier test drops those matches.
    """
    from core.completion import CompletionReference
    from core.support import symmetric_support
    from devtools.synthetic import fracture_pot, wear_breaks

    pot = make_pot("jar", rng=0, n_vertices=6000)
    broken = wear_breaks(fracture_pot(pot, 1, 0.15, rng=1))
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    reference = CompletionReference(pot.V, pot.F, n_points=20000, rng=1)
    diag = diagonal(pot.V)
    scores, off_wall = {}, {}
    for test in ("default", None):
        options = {} if test == "default" else {"outlier_factor": None}
        result = repair_rotate(broken.V, broken.F, broken.axis, mask, **options)
        scores[test] = reference.score(result.repaired_V, result.repaired_F)
        distance = np.sqrt(igl.point_mesh_squared_distance(result.fill_V, pot.V, pot.F)[0])
        off_wall[test] = np.median(distance) / diag
    assert off_wall["default"] < 0.001
    assert off_wall[None] > 5 * off_wall["default"]
    assert scores["default"] > scores[None] + 0.005 > reference.score(broken.V, broken.F)
