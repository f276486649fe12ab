"""Render the README picture: a broken pot after "Detect axis", headless with Cycles on the CPU.

The add-on is loaded from the source tree, run on a generated broken vase
with a handle, and the result rendered: the support heat map (blue = no
support, red = full support) and the detected axis drawn as an arrow (an
Empty does not render, so the arrow is a thin mesh along it).

Usage: python scripts/render_picture.py [--output docs/detect.png] [--samples 48]
"""

import argparse
import math
import sys
from pathlib import Path

import bpy
import numpy as np
from mathutils import Matrix, Vector

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the generator, imported as core (this script is not shipped)

from benchmarks.common import load_addon  # noqa: E402
from devtools.synthetic import break_pot, make_pot  # noqa: E402


def add_pot(seed):
    rng = np.random.default_rng(seed)
    pot = make_pot("vase", rng=rng, n_vertices=20000, handles=1)
    pot = break_pot(pot, fragments=1, size=0.2, rng=rng)
    # Turn the pot about its axis (+Y) so that the handle faces +X, in side view.
    handle = pot.V[pot.handle].mean(axis=0)
    turn = math.atan2(handle[2], handle[0])
    c, s = math.cos(turn), math.sin(turn)
    V = pot.V @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]).T
    mesh = bpy.data.meshes.new("vase")
    mesh.from_pydata(V.tolist(), [], pot.F.tolist())
    mesh.shade_smooth()
    obj = bpy.data.objects.new("vase", mesh)
    bpy.context.scene.collection.objects.link(obj)
    # Stand the pot up (its axis is +Y, Blender's up is +Z) and tilt it a little.
    obj.matrix_world = Matrix.Rotation(math.radians(12), 4, "Y") @ Matrix.Rotation(
        math.radians(90), 4, "X")
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    return obj


def heat_map_material():
    mat = bpy.data.materials.new("support heat map")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes["Principled BSDF"]
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_name = "axisym_support_color"
    links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
    bsdf.inputs["Roughness"].default_value = 0.55
    return mat


def add_axis_arrow(empty, length, radius):
    """A thin cylinder with a cone tip along the Empty's +Z, centred on its location."""
    mat = bpy.data.materials.new("axis")
    mat.diffuse_color = (0.02, 0.02, 0.02, 1.0)
    mat.use_nodes = True
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (
        0.02, 0.02, 0.02, 1.0)
    frame = empty.matrix_world.normalized()
    bpy.ops.mesh.primitive_cylinder_add(radius=radius, depth=length, vertices=24)
    shaft = bpy.context.active_object
    shaft.matrix_world = frame
    bpy.ops.mesh.primitive_cone_add(radius1=3 * radius, depth=8 * radius, vertices=24)
    tip = bpy.context.active_object
    tip.matrix_world = frame @ Matrix.Translation((0, 0, length / 2 + 4 * radius))
    for part in (shaft, tip):
        part.data.materials.append(mat)


def set_up_camera_and_light(obj, shift=(0.0, 0.0, 0.0), zoom=1.0):
    """Camera aimed at `obj`'s box centre moved by `shift`, `zoom` times farther; sun, world."""
    corners = [obj.matrix_world @ Vector(c) for c in obj.bound_box]
    centre = sum(corners, Vector()) / 8
    diag = (corners[6] - corners[0]).length
    target = bpy.data.objects.new("target", None)
    target.location = centre + Vector(shift)
    bpy.context.scene.collection.objects.link(target)
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    cam.location = target.location + (Vector((0.55, -1.6, 0.6)).normalized() * 1.55 * diag
                                      * zoom)
    cam.data.lens = 50
    cam.constraints.new("TRACK_TO").target = target
    bpy.context.scene.collection.objects.link(cam)
    bpy.context.scene.camera = cam
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.energy = 3.0
    sun.rotation_euler = (math.radians(40), math.radians(15), math.radians(-30))
    bpy.context.scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("studio")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.9, 0.9, 0.92, 1)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.8
    bpy.context.scene.world = world


def render(path, samples, size):
    """Render the scene with Cycles to the PNG `path` (its folder made if missing)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = True
    scene.render.resolution_x, scene.render.resolution_y = size, size
    scene.render.resolution_percentage = 100
    scene.render.threads_mode = "FIXED"
    scene.render.threads = 2
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = str(path.resolve())
    bpy.ops.render.render(write_still=True)
    print(f"wrote {path}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, default=ROOT / "docs" / "detect.png")
    parser.add_argument("--samples", type=int, default=48)
    parser.add_argument("--seed", type=int, default=6)
    parser.add_argument("--size", type=int, default=720, help="image width and height")
    args = parser.parse_args()
    bpy.ops.wm.read_homefile(use_empty=True)
    addon = load_addon()
    try:
        obj = add_pot(args.seed)
        bpy.ops.axisym.detect_axis()
        # The add-on stores the support on the object (it adds nothing to the mesh); the
        # picture shows it through a colour attribute of its own.
        from axisym.axisym_addon.helpers import heat_colors

        colours = obj.data.color_attributes.new("axisym_support_color", "FLOAT_COLOR", "POINT")
        colours.data.foreach_set("color", heat_colors(obj["axisym_support"]).ravel())
        obj.data.materials.append(heat_map_material())
        empty = obj.axisym.axis_empty
        corners = [obj.matrix_world @ Vector(c) for c in obj.bound_box]
        diag = (corners[6] - corners[0]).length
        add_axis_arrow(empty, 1.1 * diag, 0.004 * diag)
        set_up_camera_and_light(obj)
        render(args.output, args.samples, args.size)
    finally:
        addon.unregister()


if __name__ == "__main__":
    main()
