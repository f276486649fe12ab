"""Small sherds: the axis where the surface fixes it, a refusal where it does not.

The sherds are those of `benchmarks/sherds.py` (a Voronoi sherd of about a
twentieth of a generated vessel, noisy, posed at random). Before the block
jackknife the refused one got an axis 8 deg off at confidence 1.
"""

import numpy as np

from benchmarks.sherds import classify, make_sherd
from core.detect import MAX_PIECE_ANGLE_SD, AxisDetector, detect_axis


def test_a_twentieth_that_does_not_fix_its_axis_is_refused_not_given_a_wrong_one():
    sherd, _, share = make_sherd("jar", 20, 0)
    assert share < 0.08
    detector = AxisDetector(sherd.V, sherd.F)
    result = detector.detect(rng=0)
    assert result.axis is None
    assert "too small or too flat" in result.reason
    assert result.confidence == 0.0
    # The warning path (min_confidence 0) keeps the axis and says how uncertain it is.
    kept = detector.detect(rng=0, min_confidence=0.0)
    assert kept.axis is not None and kept.uncertainty["angle_deg"] > MAX_PIECE_ANGLE_SD
    assert any("too small or too flat" in note for note in kept.notes)


def test_a_twentieth_that_fixes_its_axis_gets_it_with_its_uncertainty():
    sherd, vessel_diag, share = make_sherd("bowl", 20, 0)
    assert share < 0.08
    result = detect_axis(sherd.V, sherd.F, rng=0)
    outcome, angle, offset = classify(result.axis, sherd.axis, sherd.V.mean(axis=0), vessel_diag)
    assert outcome == "right", (angle, offset)
    assert 0.5 <= result.confidence < 1.0
    assert 0 < result.uncertainty["angle_deg"] <= MAX_PIECE_ANGLE_SD
    diag = np.linalg.norm(np.ptp(sherd.V, axis=0))
    assert 0 < result.uncertainty["offset"] < 0.01 * diag
    assert result.to_json()["uncertainty"]["angle_deg"] == round(result.uncertainty["angle_deg"], 6)

