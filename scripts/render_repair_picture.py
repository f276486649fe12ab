"""Render the repair picture: a broken pot with its fill and, beside it, the printable piece.

The add-on is loaded from the source tree and run as a user would: "Detect
axis", then "Repair" with the missing piece. The original is drawn in clay,
the fill in its terracotta material, and the piece (moved aside so that it
can be seen) in its blue-green one. Headless, Cycles on the CPU; the scene
set-up is the one of render_picture.py.

Usage: python scripts/render_repair_picture.py [--output docs/repair.png] [--samples 48]
       [--mode rotate|revolve]
"""

import argparse
import math
from pathlib import Path

import bpy
from mathutils import Matrix, Vector
from render_picture import ROOT, add_pot, load_addon, render, set_up_camera_and_light


def clay_material():
    mat = bpy.data.materials.new("clay")
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.42, 0.36, 0.29, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.7
    return mat


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "repair.png")
    parser.add_argument("--samples", type=int, default=48)
    parser.add_argument("--seed", type=int, default=6)
    parser.add_argument("--mode", choices=("rotate", "revolve"), default="rotate")
    parser.add_argument("--size", type=int, default=720, help="image width and height")
    args = parser.parse_args()
    bpy.ops.wm.read_homefile(use_empty=True)
    addon = load_addon()
    try:
        obj = add_pot(args.seed)
        bpy.ops.axisym.detect_axis()
        bpy.ops.axisym.repair(mode=args.mode.upper(), make_piece=True)
        obj.data.materials.append(clay_material())
        fill = bpy.data.objects[f"{obj.name}_fill"]
        piece = bpy.data.objects[f"{obj.name}_piece"]
        for part in (fill, piece):
            for polygon in part.data.polygons:
                polygon.use_smooth = True
        corners = [obj.matrix_world @ Vector(c) for c in obj.bound_box]
        diag = (corners[6] - corners[0]).length
        centre = sum(corners, Vector()) / 8
        # Turn pot and fill about the vertical so that the fill faces the camera (which
        # looks from -Y, a little from +X), and move the piece to the right of the pot.
        gap = sum((fill.matrix_world @ v.co for v in fill.data.vertices), Vector())
        gap = gap / len(fill.data.vertices) - centre
        turn = Matrix.Translation(centre) @ Matrix.Rotation(
            math.atan2(-1.6, 0.55) - math.atan2(gap.y, gap.x), 4, "Z") @ Matrix.Translation(-centre)
        for part in (obj, fill):
            part.matrix_world = turn @ part.matrix_world
        piece.matrix_world = Matrix.Translation((0.6 * diag, 0.3 * diag, 0.0)) @ turn
        set_up_camera_and_light(obj, shift=(0.3 * diag, 0.0, 0.0), zoom=1.2)
        render(args.output, args.samples, args.size)
    finally:
        addon.unregister()


if __name__ == "__main__":
    main()
