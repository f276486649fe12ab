"""Render the band-loss repair picture: a bottle whose neck was lost all round, auto mode.

Only a sherd of the lip survived above the lost neck. The repair is run
through `core.repair` (auto mode, detected axis) and drawn headless with
Cycles on the CPU, in the materials of the add-on's results: the original in
clay, the fill in terracotta (the lip completed from rotated copies of the
sherd, the neck from the profile bridged across the gap), and the missing
piece beside it in blue-green.

Usage: python scripts/render_band_repair_picture.py [--output docs/repair_band.png]
       [--samples 32]
"""

import argparse
import math
from pathlib import Path

import bpy
import numpy as np
from mathutils import Matrix
from render_picture import ROOT, render, set_up_camera_and_light
from render_repair_picture import clay_material

from core.detect import detect_axis  # render_picture put the repository on the path
from core.repair import repair
from devtools.synthetic import break_band, make_pot


def colour_material(name, rgb):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*rgb, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.6
    return mat


def add_mesh(name, V, F, material, matrix):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(np.asarray(V).tolist(), [], np.asarray(F).tolist())
    mesh.shade_smooth()
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.matrix_world = matrix
    return obj


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "repair_band.png")
    parser.add_argument("--samples", type=int, default=32)
    parser.add_argument("--size", type=int, default=720, help="image width and height")
    parser.add_argument("--seed", type=int, default=2)
    args = parser.parse_args()
    bpy.ops.wm.read_homefile(use_empty=True)
    pot = make_pot("bottle", rng=args.seed, n_vertices=30000)
    broken = break_band(pot, 0.62, 1.05, fragment=0.25, rng=args.seed + 1)
    found = detect_axis(broken.V, broken.F, rng=0)
    result = repair(broken.V, broken.F, found.axis, found.support_mask, want_piece=True, rng=0)
    # Stand the pot up (its axis is +Y, Blender's up is +Z) and turn the sherd to the camera.
    stand = Matrix.Rotation(math.radians(90), 4, "X")
    diag = float(np.linalg.norm(np.ptp(broken.V, axis=0)))
    original = add_mesh("bottle", broken.V, broken.F, clay_material(), stand)
    add_mesh("bottle_fill", *result.fill, colour_material("fill", (0.62, 0.25, 0.12)), stand)
    add_mesh("bottle_piece", *result.piece, colour_material("piece", (0.15, 0.45, 0.42)),
             Matrix.Translation((0.55 * diag, 0.3 * diag, 0.0)) @ stand)
    set_up_camera_and_light(original, shift=(0.28 * diag, 0.0, 0.0), zoom=1.25)
    render(args.output, args.samples, args.size)
    for note in result.notes:
        print(" ", note)


if __name__ == "__main__":
    main()
