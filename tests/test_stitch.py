"""Stitching original and fill into one closed solid: exact booleans for a closed original."""

import igl
import manifold3d
import numpy as np
import pytest

from core.completion import CompletionReference
from core.repair import repair
from core.repair_revolve import signed_volume
from core.stitch import _from_manifold, _manifold, is_closed_manifold, stitch_fill
from core.support import symmetric_support
from devtools import synthetic


@pytest.fixture(scope="module")
def closed_break():
    """A jar with a corner cut away by an exact boolean: a closed solid with fracture faces."""
    intact = synthetic.make_pot("jar", rng=1, n_vertices=6000)
    cube = manifold3d.Manifold.cube([0.4, 0.4, 0.4]).translate([0.15, 0.45, 0.0])
    V, F = _from_manifold(_manifold(intact.V, intact.F) - cube)
    mask = symmetric_support(V, intact.axis, F=F).mask
    reference = CompletionReference(intact.V, intact.F, n_points=60_000, rng=0)
    return intact, V, F, mask, reference


def test_a_closed_original_is_stitched_exactly_into_one_solid(closed_break):
    intact, V, F, mask, reference = closed_break
    assert is_closed_manifold(F)
    result = repair(V, F, intact.axis, mask, stitch="auto", want_piece=True, rng=0)
    SV, SF = result.stitched
    assert is_closed_manifold(SF)
    assert len(np.unique(igl.facet_components(SF)[1])) == 1
    assert any("exact boolean union" in note for note in result.notes)
    # The original surface is kept where it is: its vertices lie on the stitched surface.
    diag = np.linalg.norm(np.ptp(V, axis=0))
    on = np.sqrt(igl.point_mesh_squared_distance(V, SV, SF)[0]) < 1e-5 * diag
    assert on.mean() > 0.9
    before = reference.score(V, F)
    after = reference.score(SV, SF)
    assert (after - before) / (1 - before) > 0.5, f"E {before:.3f} -> {after:.3f}"
    # The piece is exactly what the stitched solid adds: no clearance between them.
    PV, PF = result.piece
    assert is_closed_manifold(PF)
    added = signed_volume(SV, SF) - signed_volume(V, F)
    assert signed_volume(PV, PF) == pytest.approx(added, rel=1e-3)


def test_an_open_original_is_stitched_on_voxels_only_when_asked(closed_break):
    intact = synthetic.make_pot("jar", rng=1, n_vertices=6000)
    broken = synthetic.break_pot(intact, 1, 0.15, rng=2)
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    auto = repair(broken.V, broken.F, broken.axis, mask, stitch="auto", rng=0)
    assert auto.stitched is None and any("not stitched" in n for n in auto.notes)
    (_, SF), piece, route, _ = stitch_fill(broken.V, broken.F, *auto.fill, voxel=0.02)
    assert route == "voxel" and is_closed_manifold(SF)
    assert is_closed_manifold(piece[1])
    with pytest.raises(ValueError, match="stitch"):
        repair(broken.V, broken.F, broken.axis, mask, stitch="yes")
