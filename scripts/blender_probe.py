"""One pass of the user's path through the installed extension, step by step, timed.

Run by scripts/blender_matrix.py with the Python of a Blender environment
(scripts/blender_envs.py) and BLENDER_USER_RESOURCES set to a temporary folder:

    python scripts/blender_probe.py --zip ZIP --phase install   # install, detect, repair
    python scripts/blender_probe.py --phase enable              # a fresh start: enable only

Each step prints one line `STEP <name> ok|FAIL <seconds> <note>`. A failed step stops the
pass (the later steps print nothing). The add-on is disabled before exit: a bpy process
that exits with classes still registered hangs.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MODULE = "bl_ext.user_default.axisym"


class StepFailed(Exception):
    pass


def step(name, action):
    """Run `action()` (returns a note); print its STEP line; raise StepFailed on failure."""
    start = time.perf_counter()
    try:
        note = action() or ""
    except Exception as err:
        seconds = time.perf_counter() - start
        message = " ".join(str(err).split())[:200] or type(err).__name__
        print(f"STEP {name} FAIL {seconds:.2f} {message}", flush=True)
        traceback.print_exc()
        raise StepFailed(name) from err
    seconds = time.perf_counter() - start
    print(f"STEP {name} ok {seconds:.2f} {note}", flush=True)
    return note


def expect(condition, message):
    if not condition:
        raise AssertionError(message)


def install(bpy, zip_path):
    result = bpy.ops.extensions.package_install_files(
        filepath=str(zip_path), repo="user_default", enable_on_install=True)
    expect(result == {"FINISHED"}, f"installing returned {result}")
    if MODULE not in bpy.context.preferences.addons:
        bpy.ops.preferences.addon_enable(module=MODULE)
    expect(hasattr(bpy.ops.axisym, "detect_axis"), "enabled, but no operators registered")
    return f"Blender {bpy.app.version_string}, Python {sys.version.split()[0]}"


def enable(bpy):
    bpy.ops.preferences.addon_enable(module=MODULE)
    expect(MODULE in bpy.context.preferences.addons, "the add-on did not enable")
    expect(hasattr(bpy.ops.axisym, "detect_axis"), "enabled, but no operators registered")


def pot_in_scene(bpy):
    """A broken vase with a handle under a world transform; (object, true world axis, diag)."""
    import numpy as np
    from mathutils import Matrix
    from scipy.spatial.transform import Rotation  # scipy and igl: the bundled wheels

    from devtools import synthetic  # from the repository

    rng = np.random.default_rng(11)
    pot = synthetic.break_pot(synthetic.make_pot("vase", rng=rng, n_vertices=5000, handles=1),
                              fragments=1, size=0.2, rng=rng)
    A = np.eye(4)
    A[:3, :3] = Rotation.random(random_state=rng).as_matrix() * 1.7
    A[:3, 3] = (1.0, -2.0, 0.5)
    mesh = bpy.data.meshes.new("probe")
    mesh.from_pydata([tuple(v) for v in pot.V], [], [tuple(f) for f in pot.F])
    obj = bpy.data.objects.new("probe", mesh)
    bpy.context.scene.collection.objects.link(obj)
    obj.matrix_world = Matrix(A.tolist())
    for other in bpy.context.view_layer.objects:
        other.select_set(other is obj)
    bpy.context.view_layer.objects.active = obj
    bpy.context.view_layer.update()
    W = pot.V @ A[:3, :3].T + A[:3, 3]
    return obj, pot.axis.transformed(A), float(np.linalg.norm(W.max(axis=0) - W.min(axis=0)))


def detect(bpy, state):
    import numpy as np

    from core.axis import Axis

    obj, truth, diag = pot_in_scene(bpy)
    expect(bpy.ops.axisym.detect_axis(seed=1) == {"FINISHED"}, "detect_axis did not finish")
    empty = obj.axisym.axis_empty  # the scan's link to its axis, not a name
    expect(empty is not None, "no axis Empty was added")
    M = np.array(empty.matrix_world)
    angle = Axis(M[:3, 2], M[:3, 3]).angle_to(truth)
    offset = float(truth.distance_to_points(M[:3, 3][None])[0]) / diag
    expect(angle <= 2.0 and offset <= 0.01,
           f"axis off by {angle:.2f} deg, {100 * offset:.2f} % of the diagonal")
    state.update(obj=obj, empty=empty)
    return f"{angle:.3f} deg from the true axis"


def mean_support(obj):
    """Mean support of the scan's vertices, as Detect or Recompute stored it on the scan."""
    values = obj["axisym_support"]
    return sum(values) / len(values)


def recompute(bpy, state):
    from mathutils import Matrix

    obj, empty = state["obj"], state["empty"]
    before = mean_support(obj)
    empty.matrix_world = empty.matrix_world @ Matrix.Rotation(math.radians(20.0), 4, "X")
    bpy.context.view_layer.update()
    expect(bpy.ops.axisym.update_support() == {"FINISHED"}, "update_support did not finish")
    tilted = mean_support(obj)
    expect(tilted < 0.8 * before, f"tilting the axis 20 deg left the support at {tilted:.2f}")
    empty.matrix_world = empty.matrix_world @ Matrix.Rotation(math.radians(-20.0), 4, "X")
    bpy.context.view_layer.update()
    expect(bpy.ops.axisym.update_support() == {"FINISHED"}, "update_support did not finish")
    back = mean_support(obj)
    expect(abs(back - before) < 0.05, f"tilted back, the support is {back:.2f}, not {before:.2f}")
    return f"mean support {before:.2f}, {tilted:.2f} tilted 20 deg"


def repair(bpy, state, mode):
    obj = state["obj"]
    bpy.context.view_layer.objects.active = obj
    expect(bpy.ops.axisym.repair(mode=mode) == {"FINISHED"}, f"repair ({mode}) did not finish")
    fill = bpy.data.objects.get(obj.name + "_fill")
    expect(fill is not None and len(fill.data.polygons) > 100, "no fill (or a nearly empty one)")
    return f"fill of {len(fill.data.polygons)} faces"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--zip", type=Path, help="extension zip (phase install)")
    parser.add_argument("--phase", choices=("install", "enable"), required=True)
    args = parser.parse_args(argv)
    import bpy

    enabled = False
    try:
        if args.phase == "enable":
            step("enable", lambda: enable(bpy))
            enabled = True
            return 0
        step("install", lambda: install(bpy, args.zip))
        enabled = True
        bpy.ops.wm.read_homefile(use_empty=True)
        sys.path.insert(0, str(ROOT))
        state = {}
        step("detect", lambda: detect(bpy, state))
        step("recompute", lambda: recompute(bpy, state))
        step("rotate", lambda: repair(bpy, state, "ROTATE"))
        step("revolve", lambda: repair(bpy, state, "REVOLVE"))
        return 0
    except StepFailed:
        return 1
    finally:
        if enabled or MODULE in bpy.context.preferences.addons:
            bpy.ops.preferences.addon_disable(module=MODULE)


if __name__ == "__main__":
    status = main()
    sys.stdout.flush()
    sys.exit(status)
