"""The repair entry point: both modes on a broken pot whose intact form is known."""

import sys

import igl
import numpy as np
import pytest

from core.completion import completion_score
from core.meshutil import is_watertight, signed_volume
from core.progress import Cancelled
from core.repair import Repairer, mode_defaults, mode_options, repair
from core.repair_settings import RevolveSettings, RotateSettings
from core.support import symmetric_support
from core.validate import validate_mesh, validated_mesh
from devtools import synthetic


@pytest.fixture(scope="module")
def case():
    """An intact vase, the same vase broken, its true axis and symmetric support."""
    rng = np.random.default_rng(6)
    intact = synthetic.make_pot("vase", rng=rng, n_vertices=5000)
    broken = synthetic.break_pot(intact, fragments=1, size=0.2, rng=rng)
    support = symmetric_support(broken.V, broken.axis, F=broken.F)
    diag = float(np.linalg.norm(intact.V.max(axis=0) - intact.V.min(axis=0)))
    before = completion_score(intact.V, intact.F, broken.V, broken.F, n_points=100_000, rng=0)
    return intact, broken, support.mask, diag, before


@pytest.fixture(scope="module")
def rotated(case):
    _, broken, mask, _, _ = case
    return repair(broken.V, broken.F, broken.axis, mask, mode="rotate", want_piece=True,
                  want_profile=True, rng=0)


@pytest.fixture(scope="module")
def revolved(case):
    _, broken, mask, _, _ = case
    return repair(broken.V, broken.F, broken.axis, mask, mode="revolve", want_piece=True, rng=0)


def distance(X, V, F):
    return np.sqrt(igl.point_mesh_squared_distance(X, V, F)[0])


def missing_share(X, case, far=0.01):
    """Share of points X on the intact surface (within 2 % of the diagonal: the revolved
    solid is idealised, the pot slightly oval) but away (farther than `far` of the
    diagonal) from what is left of it: where the missing part was."""
    intact, broken, _, diag, _ = case
    on_truth = distance(X, intact.V, intact.F) < 0.02 * diag
    off_broken = distance(X, broken.V, broken.F) > far * diag
    return float(np.mean(on_truth & off_broken)), float(np.mean(on_truth))


@pytest.mark.parametrize("name", ["rotated", "revolved"])
def test_fill_lies_where_the_pot_is_missing(name, case, request):
    result = request.getfixturevalue(name)
    fill_V, fill_F = result.fill
    assert len(fill_F) > 100 and fill_F.max() < len(fill_V)
    in_missing, on_truth = missing_share(fill_V, case)
    assert on_truth > 0.9, f"{name}: only {on_truth:.0%} of the fill is on the intact surface"
    assert in_missing > 0.6, f"{name}: only {in_missing:.0%} of the fill is in the gap"


@pytest.mark.parametrize("name", ["rotated", "revolved"])
def test_repaired_mesh_wins_back_missing_volume(name, case, request):
    intact, _, _, _, before = case
    result = request.getfixturevalue(name)
    after = completion_score(intact.V, intact.F, *result.repaired, n_points=100_000, rng=0)
    won_back = (after - before) / (1 - before)
    assert won_back > 0.5, f"{name}: E {before:.3f} -> {after:.3f}"


def test_rotate_result_is_the_original_plus_fill(rotated, case):
    _, broken, _, _, _ = case
    (fill_V, fill_F), (rep_V, rep_F) = rotated.fill, rotated.repaired
    clean = validate_mesh(broken.V, broken.F)
    assert len(rep_F) == len(fill_F) + len(clean.F)
    np.testing.assert_allclose(rep_V[: len(clean.V)], clean.V)
    np.testing.assert_allclose(rep_V[len(rep_V) - len(fill_V):], fill_V)
    before, after = rotated.coverage
    assert after > before
    assert rotated.solid is None
    assert rotated.profile is not None and rotated.profile.has_base


def test_revolve_result_holds_a_closed_solid(revolved):
    solid_V, solid_F = revolved.solid
    assert is_watertight(solid_F) and signed_volume(solid_V, solid_F) > 0
    assert revolved.profile is not None and revolved.coverage is None


@pytest.mark.parametrize("name", ["rotated", "revolved"])
def test_piece_is_watertight_and_fills_the_gap(name, case, request):
    intact, broken, _, diag, _ = case
    piece_V, piece_F = request.getfixturevalue(name).piece
    assert is_watertight(piece_F)
    assert igl.is_edge_manifold(piece_F)[0]
    assert signed_volume(piece_V, piece_F) > 0
    # The piece is the missing wall: near the intact surface, and its inside
    # away from the remaining wall (the voxel clearance aside).
    assert np.quantile(distance(piece_V, intact.V, intact.F), 0.95) < 0.05 * diag
    centre = piece_V.mean(axis=0)
    assert distance(centre[None], broken.V, broken.F)[0] > 0.02 * diag


def test_piece_only_on_request_and_auto_by_default(case):
    _, broken, mask, _, _ = case
    result = repair(broken.V, broken.F, broken.axis, mask, rng=0)
    assert result.piece is None and result.profile is not None
    summary = result.summary()
    assert summary["mode"] == "auto" and summary["meshes"]["piece"] is None
    assert summary["meshes"]["fill"]["faces"] == len(result.fill[1])


def test_same_seed_same_repair_and_inputs_untouched(case):
    _, broken, mask, _, _ = case
    V, F, m = broken.V.copy(), broken.F.copy(), mask.copy()
    first = repair(V, F, broken.axis, m, mode="revolve", rng=3)
    second = repair(V, F, broken.axis, m, mode="revolve", rng=3)
    np.testing.assert_array_equal(first.fill[0], second.fill[0])
    np.testing.assert_array_equal(V, broken.V)
    np.testing.assert_array_equal(F, broken.F)
    np.testing.assert_array_equal(m, mask)


def test_support_follows_the_vertex_map(case, rotated):
    """Unused vertices put in front shift every index: the mask must follow its vertices."""
    _, broken, mask, _, _ = case
    extra = np.full((7, 3), 5.0)
    V = np.vstack([extra, broken.V])
    F = broken.F + len(extra)
    shifted = np.r_[np.ones(len(extra), dtype=bool), mask]
    # The merged duplicates make the cleaned vertices come in another order: compare sets.
    expected = rows(rotated.fill[0])
    np.testing.assert_allclose(rows(repair(V, F, broken.axis, shifted, rng=0).fill[0]),
                               expected, atol=1e-7)
    # 0/1 integers work like booleans.
    as_int = repair(V, F, broken.axis, shifted.astype(int), rng=0)
    np.testing.assert_allclose(rows(as_int.fill[0]), expected, atol=1e-7)


def rows(X):
    return np.unique(np.round(X, 8), axis=0)


def test_progress_rises_to_one_and_cancel_stops(case):
    _, broken, mask, _, _ = case
    seen = []
    repair(broken.V, broken.F, broken.axis, mask, mode="revolve", want_piece=True,
           progress=lambda f, m: seen.append(f))
    assert seen[-1] == 1.0 and all(0 <= f <= 1 for f in seen)
    assert np.all(np.diff(seen) >= 0)

    def stop(fraction, message):
        if fraction > 0.3:
            raise Cancelled("stop")

    with pytest.raises(Cancelled):
        repair(broken.V, broken.F, broken.axis, mask, mode="rotate", want_piece=True,
               progress=stop)


def test_mode_options_are_the_algorithms_keywords():
    assert "max_copies" in mode_options("rotate") and "stiffness" in mode_options("rotate")
    assert "segments" in mode_options("revolve")
    assert "rng" not in mode_options("rotate") and "progress" not in mode_options("revolve")
    assert mode_defaults("rotate")["max_distance"] == 0.01  # the paper's 1 % of the diagonal
    assert mode_defaults("revolve")["segments"] is None


def test_mode_defaults_are_the_settings_fields():
    assert mode_defaults("rotate") == vars(RotateSettings())
    assert mode_defaults("revolve") == vars(RevolveSettings())
    assert mode_options("auto")[:3] == ("max_copies", "stiffness", "blend")
    with pytest.raises(ValueError, match="unknown repair mode"):
        mode_defaults("melt")


def test_settings_objects_and_options_reach_the_algorithm(case):
    _, broken, mask, _, _ = case
    repairer = Repairer(broken.V, broken.F, broken.axis, mask)
    by_object = repairer.run(mode="revolve", settings=RevolveSettings(segments=30), rng=1)
    by_name = repairer.run(mode="revolve", segments=30, rng=1)
    np.testing.assert_array_equal(by_object.solid[1], by_name.solid[1])
    # An option replaces that field of the settings object.
    overridden = repairer.run(mode="revolve", settings=RevolveSettings(segments=30),
                              segments=24, rng=1)
    assert len(overridden.solid[0]) < len(by_object.solid[0])
    with pytest.raises(ValueError, match=r"unknown option.*max_copies.*accepted: segments"):
        repairer.run(mode="revolve", max_copies=3)
    with pytest.raises(ValueError, match="RevolveSettings"):
        repairer.run(mode="revolve", settings=RotateSettings())
    with pytest.raises(ValueError, match="fill_tolerance must be a non-negative"):
        repairer.run(mode="revolve", fill_tolerance=-1.0)
    with pytest.raises(ValueError, match="normal_angle must lie in"):
        repairer.run(mode="rotate", normal_angle=0.0)
    with pytest.raises(ValueError, match="crease_angle must lie in"):
        repairer.run(mode="auto", crease_angle=float("nan"))
    with pytest.raises(ValueError, match="outlier_factor must be a positive number"):
        repairer.run(mode="auto", outlier_factor=-1.0)


@pytest.fixture
def validations(monkeypatch):
    """Every call of `validate_mesh`, from whichever core module makes it (vertex counts)."""
    import core.validate

    calls = []
    real = core.validate.validate_mesh

    def counted(V, F, **kwargs):
        calls.append(len(V))
        return real(V, F, **kwargs)

    for name, module in list(sys.modules.items()):
        if name.startswith("core.") and getattr(module, "validate_mesh", None) is real:
            monkeypatch.setattr(module, "validate_mesh", counted)
    return calls


@pytest.mark.parametrize("mode", ["auto", "rotate", "revolve"])
def test_one_repair_validates_the_mesh_once(case, validations, mode):
    _, broken, mask, _, _ = case
    options = {} if mode == "revolve" else {"max_copies": 2}
    result = repair(broken.V, broken.F, broken.axis, mask, mode=mode, want_piece=True, rng=0,
                    **options)
    assert len(result.fill[1]) > 0 and len(result.piece[1]) > 0
    assert validations == [len(broken.V)]


def test_a_repairer_validates_once_for_all_its_runs(case, validations):
    _, broken, mask, _, _ = case
    repairer = Repairer(broken.V, broken.F, broken.axis, mask)
    repairer.run(mode="revolve", rng=0)
    repairer.run(mode="rotate", rng=0, max_copies=1)
    assert validations == [len(broken.V)]


def test_a_validated_mesh_is_what_validating_it_again_gives(case):
    """Why the validated mesh may be passed on: validation is idempotent."""
    _, broken, _, _, _ = case
    # Split seams, a degenerate face and an unused vertex for the first pass to repair.
    n = len(broken.V)
    V = np.vstack([broken.V, broken.V[:50], [[9.0, 9.0, 9.0]]])
    F = broken.F.copy()
    half = F[: len(F) // 2]
    half[half < 50] += n
    F = np.vstack([F, [[0, 0, 1]]])
    first = validate_mesh(V, F)
    assert first.notes
    again = validate_mesh(first.V, first.F)
    trusted = validated_mesh(first.V, first.F, validated=True)
    for clean in (again, trusted):
        np.testing.assert_array_equal(clean.V, first.V)
        np.testing.assert_array_equal(clean.F, first.F)
        np.testing.assert_array_equal(clean.vertex_map, np.arange(len(first.V)))
        assert clean.notes == [] and clean.n_components == first.n_components


def test_options_reach_the_algorithm_and_one_validation_serves_many_runs(case):
    _, broken, mask, _, _ = case
    repairer = Repairer(broken.V, broken.F, broken.axis, mask)
    coarse = len(repairer.run(mode="revolve", segments=24, rng=1).solid[0])
    fine = len(repairer.run(mode="revolve", segments=48, rng=1).solid[0])
    # Each profile vertex off the axis makes one ring of `segments` vertices.
    rings, rest = divmod(fine - coarse, 24)
    assert rest == 0 and rings > 10
    assert 0 <= coarse - 24 * rings <= 4  # and the poles on the axis one each


@pytest.mark.parametrize(
    "change, words",
    [
        (lambda V, F, a, m: (V, F, a, m[:-1]), "one value per vertex"),
        (lambda V, F, a, m: (V, F, a, np.zeros_like(m)), "empty"),
        (lambda V, F, a, m: (V, F, a, m * 0.5), "boolean"),
        (lambda V, F, a, m: (V, F, a.to_dict(), m), "Axis"),
        (lambda V, F, a, m: (V[:, :2], F, a, m), "3"),
        (lambda V, F, a, m: (V, F + len(V), a, m), "index|indices|range"),
    ],
)
def test_bad_input_raises_a_clear_value_error(case, change, words):
    _, broken, mask, _, _ = case
    V, F, axis, m = change(broken.V, broken.F, broken.axis, mask)
    with pytest.raises(ValueError, match=words):
        repair(V, F, axis, m)


def test_bad_mode_or_option(case):
    _, broken, mask, _, _ = case
    with pytest.raises(ValueError, match="unknown repair mode"):
        repair(broken.V, broken.F, broken.axis, mask, mode="mirror")
    with pytest.raises(ValueError, match="segments"):
        repair(broken.V, broken.F, broken.axis, mask, mode="rotate", segments=10)


def test_support_of_unused_vertices_only(case):
    _, broken, _, _, _ = case
    V = np.vstack([np.full((3, 3), 5.0), broken.V])
    m = np.r_[np.ones(3, dtype=bool), np.zeros(len(broken.V), dtype=bool)]
    with pytest.raises(ValueError, match="no triangle uses"):
        Repairer(V, broken.F + 3, broken.axis, m)


def test_a_support_too_small_is_refused(case):
    _, broken, _, _, _ = case
    few = np.zeros(len(broken.V), dtype=bool)
    few[broken.F[:3].ravel()] = True
    for mode in ("rotate", "revolve"):
        with pytest.raises(ValueError):
            repair(broken.V, broken.F, broken.axis, few, mode=mode)


def test_an_intact_pot_needs_no_fill_and_no_piece():
    pot = synthetic.make_pot("vase", rng=np.random.default_rng(6), n_vertices=5000)
    mask = symmetric_support(pot.V, pot.axis, F=pot.F).mask
    result = repair(pot.V, pot.F, pot.axis, mask, want_piece=True, rng=0)
    assert result.fill[0].shape == (0, 3) and result.fill[1].shape == (0, 3)
    assert result.piece[1].shape == (0, 3)
    assert result.coverage[0] > 0.99
    assert any("no missing piece" in note for note in result.notes)
