"""The missing piece alone, as a closed solid for 3D printing: completed solid minus original.

libigl's Python package has no mesh booleans, and the damaged original is
an open surface anyway, so the difference is taken on a voxel grid:

- inside the completed solid: winding number above one half at the voxel
  centres;
- covered by the original: closer to its surface than a tolerance, or inside
  it by winding number where it is closed enough for that to hold;
- piece = inside solid and not covered; a morphological opening removes the
  thin slivers left along the original's surface where the two do not match
  exactly, and components below a minimum volume are dropped;
- marching cubes of the (lightly blurred) occupancy, padded with empty
  voxels, gives a closed surface; where the piece meets air the field is
  the signed distance to the completed solid, so those faces lie on its.
"""

from __future__ import annotations

import igl
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from .meshutil import (
    bounding_box_diagonal,
    distance_within,
    is_watertight,
    occupancy,
    signed_volume,
)
from .progress import report
from .validate import validated_mesh


def solid_thickness(V, F, volume=None):
    """Typical thickness of a thin-walled closed solid: twice its volume over its area.

    `volume`, the solid's absolute volume, when already at hand.
    """
    if volume is None:
        volume = abs(signed_volume(V, F))
    area = float(igl.doublearea(V, F).sum()) / 2.0
    return 2.0 * volume / area


def missing_piece(
    solid_V,
    solid_F,
    original_V,
    original_F,
    *,
    voxel=None,
    tolerance=None,
    min_volume=None,
    progress=None,
    validated=False,
):
    """The part of a completed solid that the original does not have, as a closed mesh.

    Parameters
    ----------
    solid_V : (p, 3) float
        Vertices of the completed solid (closed surface, or overlapping
        closed parts).
    solid_F : (q, 3) int
        Its triangles.
    original_V : (n, 3) float
        Vertices of the damaged original (may be open).
    original_F : (m, 3) int
        Its triangles.
    voxel : float, optional
        Voxel edge length. Default: a quarter of the solid's typical wall
        thickness, between 1/300 and 1/100 of the solid's diagonal.
    tolerance : float, optional
        Points closer than this to the original's surface count as original.
        Default: one voxel. It is also the clearance left between the piece
        and the break, which helps a printed piece fit.
    min_volume : float, optional
        Smaller parts of the piece are dropped. Default: 0.2 % of the
        solid's volume, and never below 30 voxels.
    progress : callable, optional
        `progress(fraction, message)`; may raise `core.progress.Cancelled`.
    validated : bool
        Both meshes came out of `core.validate.validate_mesh` (or are built
        from meshes that did): they are used as they are.

    Returns
    -------
    V : (a, 3) float
        Vertices of the piece (empty if nothing is missing).
    F : (b, 3) int
        Its triangles: closed, edge-manifold, outward-oriented.

    Raises
    ------
    ValueError
        Bad meshes, or a piece that could not be made watertight.
    """
    solid = validated_mesh(solid_V, solid_F, validated)
    original = validated_mesh(original_V, original_F, validated)
    original = _Surface(original.V, original.F)
    SV, SF = solid.V, solid.F
    voxel, tolerance, min_volume, thickness = _piece_sizes(SV, SF, voxel, tolerance, min_volume)

    report(progress, 0.0, "where the original is missing")
    grid = _VoxelBand.near_missing(SV, SF, original, voxel, tolerance, thickness)
    if grid is None:
        report(progress, 1.0, "nothing is missing")
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    piece, air = grid.piece(SV, SF, original, tolerance, progress)

    report(progress, 0.8, "removing slivers")
    piece = _without_slivers(piece, voxel, min_volume)
    if not piece.any():
        report(progress, 1.0, "nothing is missing")
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)

    report(progress, 0.9, "surface of the piece")
    V, F = _closed_surface(piece, grid.origin, voxel, grid.pad, solid=(SV, SF), air=air)
    report(progress, 1.0, "done")
    return V, F


def piece_voxel(SV, SF, thickness=None):
    """The default voxel edge of `missing_piece`: a quarter of the solid's thickness.

    Clipped to 1/300-1/100 of the bounding-box diagonal.

    Parameters
    ----------
    SV : (n, 3) float
    SF : (m, 3) int
    thickness : float, optional
        `solid_thickness(SV, SF)`, when already at hand.

    Returns
    -------
    float
    """
    diag = bounding_box_diagonal(SV)
    if thickness is None:
        thickness = solid_thickness(SV, SF)
    return float(np.clip(thickness / 4.0, diag / 300.0, diag / 100.0))


def _piece_sizes(SV, SF, voxel, tolerance, min_volume):
    """The voxel edge, original tolerance, smallest part volume (defaults filled in), thickness.

    The solid's volume and `solid_thickness` are measured once here for all of them.
    """
    volume = abs(signed_volume(SV, SF))
    thickness = solid_thickness(SV, SF, volume)
    voxel = float(piece_voxel(SV, SF, thickness) if voxel is None else voxel)
    if not voxel > 0:
        raise ValueError("voxel must be a positive length")
    if tolerance is None:
        tolerance = voxel
    if min_volume is None:
        min_volume = max(0.002 * volume, 30 * voxel**3)
    return voxel, tolerance, min_volume, thickness


class _VoxelBand:
    """The voxels near the part of the solid's surface that the original does not cover.

    Only they can belong to the piece, so all work is restricted to them:
    `ijk` (k, 3) int are their indices in a grid of `counts` voxels of edge
    `voxel` whose voxel (0, 0, 0) is centred on `origin`, with `pad` empty
    layers all round; `centres` (k, 3) float are their centres.
    """

    pad = 2
    block = 4

    def __init__(self, ijk, centres, counts, origin):
        self.ijk, self.centres, self.counts, self.origin = ijk, centres, counts, origin

    @classmethod
    def near_missing(cls, SV, SF, original, voxel, tolerance, thickness):
        """The band around the solid's vertices off the original, or None if there are none.

        `thickness` is `solid_thickness(SV, SF)`.
        """
        seeds = SV[~original.within(SV, tolerance)]
        if len(seeds) == 0:
            return None
        reach = thickness + float(igl.avg_edge_length(SV, SF)) + 2 * voxel
        # The grid spans only the seeds' surroundings (two empty layers all round).
        pad, block = cls.pad, cls.block
        tree = cKDTree(seeds)
        lo = np.maximum(SV.min(axis=0), seeds.min(axis=0) - reach)
        hi = np.minimum(SV.max(axis=0), seeds.max(axis=0) + reach)
        counts = np.ceil((hi - lo) / voxel).astype(int) + 1 + 2 * pad
        origin = lo - pad * voxel
        # Blocks of block**3 voxels first: a cheap test rules out most of the grid.
        blocks = -(-counts // block)
        block_ijk = np.stack(np.meshgrid(*[np.arange(b) for b in blocks], indexing="ij"), -1)
        block_centres = origin + (block_ijk.reshape(-1, 3) + 0.5) * block * voxel - 0.5 * voxel
        half_diagonal = 0.5 * np.sqrt(3.0) * block * voxel
        near, _ = tree.query(block_centres, distance_upper_bound=reach + half_diagonal)
        active_blocks = np.flatnonzero(np.isfinite(near))
        offsets = np.stack(np.meshgrid(*[np.arange(block)] * 3, indexing="ij"), -1).reshape(-1, 3)
        ijk = (block_ijk.reshape(-1, 3)[active_blocks][:, None, :] * block + offsets).reshape(-1, 3)
        ijk = ijk[(ijk < counts).all(axis=1)]
        centres = origin + ijk * voxel
        close, _ = tree.query(centres, distance_upper_bound=reach)
        return cls(ijk[np.isfinite(close)], centres[np.isfinite(close)], counts, origin)

    def piece(self, SV, SF, original, tolerance, progress):
        """(counts) bool grids: voxels inside the solid and not covered by the original, and
        voxels found outside the solid (air; untested voxels are not)."""
        report(progress, 0.1, "occupancy of the completed solid")
        # Beside an original vertex a voxel is covered whatever the solid: not tested.
        tested = np.flatnonzero(original.far_from_vertices(self.centres, tolerance))
        in_solid = occupancy(SV, SF, self.centres[tested])
        air = np.zeros(tuple(self.counts), dtype=bool)
        outside = self.ijk[tested[~in_solid]]
        air[outside[:, 0], outside[:, 1], outside[:, 2]] = True
        candidates = tested[in_solid]
        report(progress, 0.5, "distance to the original")
        covered = original.squared_distance(self.centres[candidates]) < tolerance**2
        report(progress, 0.7, "occupancy of the original")
        rest = ~covered
        covered[rest] = occupancy(original.V, original.F, self.centres[candidates[rest]])
        piece = np.zeros(tuple(self.counts), dtype=bool)
        inside_piece = self.ijk[candidates[~covered]]
        piece[inside_piece[:, 0], inside_piece[:, 1], inside_piece[:, 2]] = True
        return piece, air


class _Surface:
    """A mesh with a kd-tree of its vertices and an AABB tree of its triangles.

    Each is built when first needed and serves every later query: the band
    and the piece measure distances to the same original (a tree of a 1M
    vertex scan costs about a second to build).
    """

    def __init__(self, V, F):
        self.V, self.F = V, F
        self._vertex_tree = self._face_tree = None

    def far_from_vertices(self, points, tolerance):
        """(p,) bool: no vertex closer than `tolerance` to each point (p, 3).

        Such a point may still be that close to the surface, between vertices.
        """
        if self._vertex_tree is None:
            self._vertex_tree = cKDTree(self.V)
        distance, _ = self._vertex_tree.query(points, distance_upper_bound=tolerance)
        return ~(distance < tolerance)

    def squared_distance(self, points):
        """(p,) float: squared distance of each point (p, 3) to the triangles."""
        if self._face_tree is None:
            self._face_tree = igl.AABB()
            self._face_tree.init(self.V, self.F)
        return self._face_tree.squared_distance(self.V, self.F, np.asarray(points, float))[0]

    def within(self, points, tolerance):
        """(p,) bool: each point (p, 3) at most `tolerance` from the surface.

        A vertex that close settles it; the distance to the triangles is measured
        only for the other points (most solid vertices are the original's own).
        """
        within = ~self.far_from_vertices(points, tolerance)
        rest = np.flatnonzero(~within)
        within[rest] = self.squared_distance(points[rest]) <= tolerance**2
        return within


def _without_slivers(piece, voxel, min_volume):
    """The voxel grid after a morphological opening, without parts under `min_volume`."""
    piece = ndimage.binary_opening(piece, structure=ndimage.generate_binary_structure(3, 1))
    labels, n_labels = ndimage.label(piece)
    if n_labels:
        sizes = np.bincount(labels.ravel())[1:] * voxel**3
        big = np.flatnonzero(sizes >= min_volume) + 1
        piece = np.isin(labels, big)
    return piece


def _closed_surface(piece, origin, voxel, pad, solid=None, air=None):
    """Closed outward surface (V, F) of a non-empty voxel grid whose voxel 0 is at `origin`.

    The field is the lightly blurred grid; with the completed `solid` (V, F) and the
    `air` grid (voxels found outside it), the surface follows the solid's own where the
    piece meets air, by the signed distance to it there, instead of standing a fraction
    of a voxel inside it (a wall four voxels thick lost about a tenth of its thickness).
    Along the original the blurred grid keeps the clearance.
    """
    # Crop to the piece with empty layers all round, so that its surface closes.
    found = np.argwhere(piece)
    first = found.min(axis=0) - pad
    last = found.max(axis=0) + pad + 1
    piece = piece[first[0] : last[0], first[1] : last[1], first[2] : last[2]]
    shape = np.array(piece.shape)
    corner = origin + first * voxel

    field = ndimage.gaussian_filter(piece.astype(float), sigma=0.6) - 0.5
    if solid is not None:
        air = air[first[0] : last[0], first[1] : last[1], first[2] : last[2]]
        _follow_solid(field, piece, air, corner, voxel, solid)
    # Marching cubes wants x fastest: transpose the (x, y, z) array to (z, y, x) order.
    axes = [corner[k] + voxel * np.arange(shape[k]) for k in range(3)]
    Z, Y, X = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    grid = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    values = np.ascontiguousarray(field.transpose(2, 1, 0)).ravel()
    V, F, _ = igl.marching_cubes(values, grid, int(shape[0]), int(shape[1]), int(shape[2]), 0.0)
    V, F = np.asarray(V), np.asarray(F, dtype=np.int64)
    if signed_volume(V, F) < 0:
        F = F[:, ::-1]
    if not is_watertight(F):
        raise ValueError("the missing piece could not be made watertight; try another voxel size")
    return V, np.ascontiguousarray(F)


def _follow_solid(field, piece, air, corner, voxel, solid):
    """Set `field` (blurred grid minus a half, in place) to the signed distance to `solid`
    at the voxels where the piece meets air: the air voxels beside the piece and the piece
    voxels beside them, in units of the blurred step's slope near its half (2/3 a voxel)."""
    meets = air & ndimage.binary_dilation(piece)
    inner = piece & ndimage.binary_dilation(meets)
    idx = np.vstack([np.argwhere(meets), np.argwhere(inner)])
    if len(idx) == 0:
        return
    # Off zero, so that no grid point lies on the surface extracted; a blurred value is
    # about 2/3 of the distance in voxels near the half.
    distance = distance_within(*solid, corner + idx * voxel, 1.5 * voxel)
    scaled = np.maximum(distance / voxel, 1e-6) * (2.0 / 3.0)
    n_air = int(meets.sum())
    field[tuple(idx[:n_air].T)] = -scaled[:n_air]
    field[tuple(idx[n_air:].T)] = scaled[n_air:]
