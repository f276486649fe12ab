import dataclasses
import json

import igl
import numpy as np
import pytest
from fuzz_corpus import quad_vase
from helpers import blob_mesh, box_mesh, broken_pot, diagonal, sphere_mesh

from core.axis import Axis
from core.detect import (
    DEFAULT_PARAMETERS,
    DEFAULT_SETTINGS,
    PAPER_PARAMETERS,
    PAPER_SETTINGS,
    DetectionSettings,
    angular_extent,
    detect_axis,
    resolve_parameters,
    resolve_settings,
)
from core.progress import Cancelled
from core.refine_axis import sphere_likeness, vertex_normals
from devtools import synthetic


@pytest.mark.parametrize("keep, seed, kind", [(1.0, 1, "vase"), (0.5, 2, "jar"), (0.5, 3, "bowl"),
                                              (0.25, 4, "bottle"), (0.25, 5, "vase")])
def test_axis_of_broken_pots_with_handles(keep, seed, kind):
    pot = broken_pot(keep, seed=seed, kind=kind)
    result = detect_axis(pot.V, pot.F, rng=0)
    assert result.axis is not None, result.reason
    diag = diagonal(pot.V)
    assert result.axis.angle_to(pot.axis) < 2.0
    assert result.axis.offset_to(pot.axis, pot.V.mean(axis=0)) < 0.01 * diag
    assert result.confidence > 0.5
    assert result.support.shape == (len(pot.V),)
    if pot.handle.any():
        assert result.support[pot.handle].mean() < 0.5 * result.support[~pot.handle].mean()


def test_same_seed_same_answer(half_pot):
    a = detect_axis(half_pot.V, half_pot.F, rng=7)
    b = detect_axis(half_pot.V, half_pot.F, rng=7)
    assert np.array_equal(a.axis.direction, b.axis.direction)
    assert np.array_equal(a.axis.point, b.axis.point)
    assert np.array_equal(a.support, b.support)


def test_paper_method_runs_its_own_parameters(half_pot):
    result = detect_axis(half_pot.V, half_pot.F, method="paper", rng=0,
                         descriptor_options={"eigenpairs": 60})
    assert result.parameters["method"] == "paper"
    assert result.parameters["refine_axis"] is False
    assert result.parameters["support_measure"] == "count"
    assert result.axis is not None
    # The paper's pipeline is less precise but must find the same axis.
    assert result.axis.angle_to(half_pot.axis) < 10


@pytest.mark.parametrize("name, mesh", [("box", box_mesh()), ("slab", box_mesh((1, 0.08, 1.4))),
                                        ("sphere", sphere_mesh(4)), ("blob", blob_mesh(0)),
                                        ("blob2", blob_mesh(3))])
def test_no_axis_without_axial_symmetry(name, mesh):
    V, F = mesh
    result = detect_axis(V, F, rng=0)
    assert result.axis is None, f"{name}: confident axis on a non-symmetric shape"
    assert isinstance(result.reason, str) and result.reason
    assert result.confidence < 0.5
    assert not result.support_mask.any()
    doc = result.to_json()
    assert doc["axis"] is None and doc["reason"] == result.reason


def test_a_bowl_mostly_spherical_keeps_the_axis_its_foot_and_lip_sherd_fix():
    # A bowl that lost its upper band all round, a quarter of the lip left: over half its
    # area is two concentric spherical caps, but the foot, floor and lip sherd fix the axis.
    pot = synthetic.make_pot("bowl", rng=0, n_vertices=8000)
    broken = synthetic.break_band(pot, 0.62, 1.05, fragment=0.25, rng=1)
    areas = igl.massmatrix(broken.V, broken.F).diagonal()
    normals = vertex_normals(broken.V, broken.F)
    scale = diagonal(broken.V)
    # Half the area passes within 1 % of the diagonal of one point, not nine tenths.
    assert sphere_likeness(broken.V, normals, areas, scale=scale)[1] < 0.01
    assert sphere_likeness(broken.V, normals, areas, scale=scale, share=0.9)[1] > 0.05
    result = detect_axis(broken.V, broken.F, rng=0)
    assert result.axis is not None, result.reason
    assert result.axis.angle_to(broken.axis) < 0.1


def test_unreferenced_and_duplicate_vertices_keep_the_input_indexing(half_pot):
    V = np.vstack([half_pot.V, [[100.0, 100.0, 100.0]]])
    result = detect_axis(V, half_pot.F, rng=0)
    assert result.support.shape == (len(V),) and result.support[-1] == 0
    assert any("no face uses" in note for note in result.notes)


def test_progress_and_cancel(half_pot):
    seen = []
    detect_axis(half_pot.V, half_pot.F, rng=0, progress=lambda f, m: seen.append(f))
    assert seen[0] == 0 and seen[-1] == 1 and seen == sorted(seen)

    def cancel(fraction, message):
        if fraction > 0.5:
            raise Cancelled

    with pytest.raises(Cancelled):
        detect_axis(half_pot.V, half_pot.F, rng=0, progress=cancel)


def test_json_document_is_the_contract(half_pot):
    doc = json.loads(json.dumps(detect_axis(half_pot.V, half_pot.F, rng=0).to_json()))
    assert set(doc) >= {"axis", "reason", "confidence", "support", "mesh", "timings", "parameters"}
    assert np.linalg.norm(doc["axis"]["direction"]) == pytest.approx(1)
    assert doc["mesh"] == {"vertices": len(half_pot.V), "faces": len(half_pot.F)}
    assert set(doc["support"]) == {"fraction", "threshold"}
    assert doc["uncertainty"] is None  # only pieces under half a turn get one


def test_settings_are_typed_frozen_and_named_as_the_json():
    settings = resolve_settings("paper", k=50)
    assert isinstance(settings, DetectionSettings) and settings.k == 50
    assert settings.axial_alpha == PAPER_SETTINGS.axial_alpha
    with pytest.raises(dataclasses.FrozenInstanceError):
        settings.k = 3
    as_dict = settings.as_dict()
    as_dict["descriptor_options"]["eigenpairs"] = 1  # a copy: the settings keep theirs
    assert settings.descriptor_options["eigenpairs"] == 300
    assert DEFAULT_SETTINGS.support_options() == {"lam": 0.01, "measure": "coverage",
                                                  "threshold": 0.5}
    assert resolve_settings(k=None) == DEFAULT_SETTINGS  # None keeps the method's value


def test_parameters():
    assert resolve_parameters("paper") == PAPER_PARAMETERS
    assert resolve_parameters(k=50)["k"] == 50 and DEFAULT_PARAMETERS["k"] == 200
    with pytest.raises(ValueError, match="unknown parameter"):
        resolve_parameters(wobble=1)
    with pytest.raises(ValueError, match="unknown method"):
        resolve_parameters("magic")
    with pytest.raises(ValueError):
        resolve_parameters(samples=2)


def test_bad_mesh_is_a_value_error():
    with pytest.raises(ValueError, match="point clouds"):
        detect_axis(np.random.default_rng(0).random((500, 3)), np.zeros((0, 3), int))


def test_confidence_of_a_given_axis(half_pot):
    from core.axis import Axis
    from core.detect import AxisDetector

    detector = AxisDetector(half_pot.V, half_pot.F)
    true = half_pot.axis
    tilt = np.cross(true.direction, [0.3, 0.5, 0.8])
    tilted = Axis(true.direction + 0.35 * tilt / np.linalg.norm(tilt), true.point)
    assert detector.confidence(true) > 0.9
    assert detector.confidence(tilted) < 0.5 * detector.confidence(true)


def test_angular_extent_of_a_coarse_wall_counts_its_faces():
    # 29 columns over 0.7 of the turn: farther apart than the 5-degree bins.
    V, Q = quad_vase(arc=0.7)
    F = np.concatenate([Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]])
    axis = Axis([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
    everything = np.ones(len(V), dtype=bool)
    assert angular_extent(V, axis, everything) < 0.45
    assert angular_extent(V, axis, everything, F) == pytest.approx(0.7, abs=0.03)
    # An exact 70 % vase is no piece: its axis, with full confidence.
    result = detect_axis(V, F, rng=0)
    assert result.axis.angle_to(axis) < 0.1 and result.uncertainty is None
