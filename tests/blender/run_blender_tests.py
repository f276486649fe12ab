"""Tests of the AxiSym extension inside the real Blender, headless.

Run with Blender as a Python module (the test set-up installs it):
    python tests/blender/run_blender_tests.py [--zip PATH]
or with a Blender binary (4.2 to 4.5):
    blender -b --factory-startup --python-exit-code 1 \
        --python tests/blender/run_blender_tests.py -- [--zip PATH]

Without --zip, the module run builds the extension first; a Blender binary
takes the zip for this platform from dist/ (build it with
scripts/build_extension.py). The script re-runs itself in a fresh Blender with
a temporary user-resources folder, so the user's own preferences and
extensions are never touched, installs the zip with Blender's extension
installer, enables it and runs the checks below. Exit status 0 means every
check passed. The add-on is always disabled again before exit: a bpy process
that exits with classes still registered hangs.
"""

import argparse
import atexit
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CHILD_FLAG = "AXISYM_BLENDER_TEST_RESOURCES"
MODULE = "bl_ext.user_default.axisym"
IN_BLENDER_BINARY = "bpy" in sys.modules  # a Blender binary preloads bpy; the module does not


def script_args():
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]
    parser = argparse.ArgumentParser(description="AxiSym tests in real Blender")
    parser.add_argument("--zip", type=Path, help="extension zip to install (default: build one)")
    parser.add_argument("--seed", type=int, default=7, help="seed of the pot and its pose")
    return parser.parse_args(argv)


def platform_suffix():
    machine = platform.machine().lower()
    arch = "arm64" if machine in ("arm64", "aarch64") else "x64"
    system = {"darwin": "macos", "win32": "windows"}.get(sys.platform, "linux")
    return f"{system}_{arch}"


def find_zip(args, workdir):
    """The extension zip to test: given, built now (module run) or taken from dist/."""
    if args.zip is not None:
        return args.zip.resolve()
    if not IN_BLENDER_BINARY:
        out = workdir / "dist"
        subprocess.run([sys.executable, str(ROOT / "scripts" / "build_extension.py"),
                        "--output-dir", str(out)], check=True, stdout=subprocess.DEVNULL)
    else:
        out = ROOT / "dist"
    found = sorted(out.glob(f"axisym-*-{platform_suffix()}.zip"))
    if not found:
        raise SystemExit(f"no extension zip for {platform_suffix()} in {out}: "
                         "run scripts/build_extension.py first")
    return found[-1]


def relaunch(args):
    """Run this script again in a fresh Blender with temporary user resources."""
    workdir = Path(tempfile.mkdtemp(prefix="axisym-blender-test-"))
    try:
        zip_path = find_zip(args, workdir)
        resources = workdir / "user-resources"
        resources.mkdir()
        env = dict(os.environ, BLENDER_USER_RESOURCES=str(resources),
                   **{CHILD_FLAG: str(resources)})
        rest = ["--zip", str(zip_path), "--seed", str(args.seed)]
        if IN_BLENDER_BINARY:
            import bpy

            cmd = [bpy.app.binary_path, "-b", "--factory-startup", "--python-exit-code", "1",
                   "--python", __file__, "--", *rest]
        else:
            cmd = [sys.executable, __file__, *rest]
        return subprocess.run(cmd, env=env).returncode
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


# ---------------------------------------------------------------- the checks
# Everything below runs in the child process, inside Blender.


def check(condition, message):
    if not condition:
        raise AssertionError(message)


class Session:
    """The installed extension and a test pot, shared by the checks."""

    def __init__(self, args):
        import bpy

        self.bpy = bpy
        self.args = args
        self.resources = Path(os.environ[CHILD_FLAG])
        self.enabled = False

    def install(self):
        bpy = self.bpy
        result = bpy.ops.extensions.package_install_files(
            filepath=str(self.args.zip), repo="user_default", enable_on_install=True
        )
        check(result == {"FINISHED"}, f"installing {self.args.zip.name} returned {result}")
        if MODULE not in bpy.context.preferences.addons:
            bpy.ops.preferences.addon_enable(module=MODULE)
        self.enabled = True
        atexit.register(self.disable)
        bpy.ops.wm.read_homefile(use_empty=True)

    def disable(self):
        if self.enabled:
            self.enabled = False
            self.bpy.ops.preferences.addon_disable(module=MODULE)

    def new_scene(self):
        self.bpy.ops.wm.read_homefile(use_empty=True)

    def add_mesh(self, name, V, F, matrix=None):
        bpy = self.bpy
        from mathutils import Matrix

        mesh = bpy.data.meshes.new(name)
        mesh.from_pydata([tuple(v) for v in V], [], [tuple(f) for f in F])
        mesh.validate()
        obj = bpy.data.objects.new(name, mesh)
        bpy.context.scene.collection.objects.link(obj)
        if matrix is not None:
            obj.matrix_world = Matrix(matrix.tolist())
        self.make_active(obj)
        return obj

    def make_active(self, obj):
        view_layer = self.bpy.context.view_layer
        for other in view_layer.objects:
            other.select_set(False)
        if obj is not None:
            obj.select_set(True)
        view_layer.objects.active = obj
        view_layer.update()


    def select(self, objects, active):
        view_layer = self.bpy.context.view_layer
        for other in view_layer.objects:
            other.select_set(other in objects)
        view_layer.objects.active = active
        view_layer.update()


def make_test_pot(seed, n_vertices=4000, handles=2, kind="vase"):
    """(V, F, handle mask, axis) of a broken pot with handles, in its own frame.

    Its frame: axis +Y through the origin, base at height 0, rim at 1.
    """
    import numpy as np

    from devtools.synthetic import break_pot, make_pot

    rng = np.random.default_rng(seed)
    pot = make_pot(kind, rng=rng, n_vertices=n_vertices, handles=handles)
    pot = break_pot(pot, fragments=1, size=0.2, rng=rng)
    return pot.V, pot.F, pot.handle, pot.axis


def world_pose(seed):
    """A random object transform (4, 4): rotation, uniform scale and translation."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed + 1)
    A = np.eye(4)
    A[:3, :3] = Rotation.random(random_state=rng).as_matrix() * rng.uniform(0.5, 3.0)
    A[:3, 3] = rng.uniform(-5.0, 5.0, 3)
    return A


def vertex_coordinates(obj):
    import numpy as np

    co = np.empty(3 * len(obj.data.vertices))
    obj.data.vertices.foreach_get("co", co)
    return co.reshape(-1, 3)


def world_vertices(obj):
    import numpy as np

    M = np.array(obj.matrix_world)
    return vertex_coordinates(obj) @ M[:3, :3].T + M[:3, 3]


def world_mesh(obj):
    """World vertices (n, 3) and triangles (m, 3) of a mesh object."""
    import numpy as np

    mesh = obj.data
    mesh.calc_loop_triangles()
    F = np.empty(3 * len(mesh.loop_triangles), dtype=np.int64)
    mesh.loop_triangles.foreach_get("vertices", F)
    return world_vertices(obj), F.reshape(-1, 3)


def support_weights(obj):
    """The support of every vertex: the painted group (NaN where not in it), else as stored."""
    import numpy as np

    if "axisym_support" not in obj.vertex_groups:
        check("axisym_support" in obj, f"'{obj.name}' has no support")
        return np.array(obj["axisym_support"], dtype=float)
    group = obj.vertex_groups["axisym_support"].index
    weights = np.full(len(obj.data.vertices), np.nan)
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group == group:
                weights[v.index] = g.weight
    return weights


def empty_axis(empty):
    """The world axis an Empty shows: its +Z through its location."""
    import numpy as np

    from core.axis import Axis

    M = np.array(empty.matrix_world)
    return Axis(M[:3, 2], M[:3, 3])


def diagonal(X):
    import numpy as np

    return float(np.linalg.norm(X.max(axis=0) - X.min(axis=0)))


def scene_state(bpy):
    """What an operator could add or change: objects, their transforms, data and links."""
    import numpy as np

    state = {}
    for o in bpy.data.objects:
        # Reading `o.axisym` may add its (empty) storage to the keys: leave it out.
        entry = [o.type, o.parent.name if o.parent else None,
                 np.array(o.matrix_world).round(9).tolist(),
                 sorted(k for k in o.keys() if k != "axisym"),
                 o.axisym.has_axis, o.axisym.role,
                 o.axisym.axis_empty.name if o.axisym.axis_empty else None]
        if o.type == "MESH":
            entry += [sorted(a.name for a in o.data.attributes),
                      sorted(g.name for g in o.vertex_groups),
                      o.data.color_attributes.active_color_name,
                      o.data.color_attributes.default_color_name,
                      vertex_coordinates(o).round(9).tolist()]
        state[o.name] = entry
    return state


def same_scene(before, after):
    """True if two `scene_state`s agree; prints what differs otherwise."""
    if before == after:
        return True
    for name in sorted(set(before) | set(after)):
        if before.get(name) != after.get(name):
            print(f"    changed: {name}: {before.get(name)} -> {after.get(name)}"[:600])
    return False


def expect_error(session, words, operator="detect_axis", **settings):
    """The operator must raise RuntimeError mentioning `words` and change nothing."""
    bpy = session.bpy
    before = scene_state(bpy)
    try:
        getattr(bpy.ops.axisym, operator)(**settings)
    except RuntimeError as err:
        message = str(err)
    else:
        raise AssertionError(f"{operator} ran without an error")
    check(words.lower() in message.lower(), f"the error does not mention {words!r}: {message}")
    check(len(message.strip().splitlines()) == 1 or "Traceback" not in message,
          f"not a one-line report: {message}")
    check(same_scene(before, scene_state(bpy)), f"a failed {operator} changed the scene")
    return message


def start_run(bpy, name="detect_axis", **settings):
    """The interactive run of an operator, started in a worker process: (run, reports).

    Background Blender has no event loop, so modal operators never run there:
    the operator's gathering step is bound to a plain object and the worker is
    followed by hand, as the modal timer would.
    """
    import types

    cls = getattr(bpy.types, f"AXISYM_OT_{name}")
    steps = types.SimpleNamespace(reports=[])
    for prop in getattr(bpy.ops.axisym, name).get_rna_type().properties:
        if prop.identifier != "rna_type":
            setattr(steps, prop.identifier, settings.get(prop.identifier, prop.default))
    steps.properties = types.SimpleNamespace(is_property_set=lambda n: n in settings)
    steps.report = lambda kind, message: steps.reports.append((set(kind), message))
    run = types.MethodType(cls._gather, steps)(bpy.context)
    check(run is not None, f"{name} did not start: {steps.reports}")
    return run.start(), steps.reports


def follow(run, timeout=120):
    """Wait for a worker as the modal timer does; returns the progress messages seen."""
    import time

    messages = set()
    deadline = time.monotonic() + timeout
    while not run.done and time.monotonic() < deadline:
        messages.add(run.message)
        time.sleep(0.02)
    check(run.done, f"the worker did not finish in {timeout} s")
    return messages


ENABLE_TIMER = f"""
import importlib, time
import bpy
start = time.perf_counter()
module = importlib.import_module({MODULE!r})
module.register()
seconds = time.perf_counter() - start
module.unregister()
print(f"ENABLE_SECONDS {{seconds:.6f}}")
"""


def enable_seconds(session):
    """Seconds to import and register the installed add-on in a fresh Blender process."""
    if IN_BLENDER_BINARY:
        import bpy

        cmd = [bpy.app.binary_path, "-b", "--factory-startup", "--python-expr", ENABLE_TIMER]
    else:
        cmd = [sys.executable, "-c", ENABLE_TIMER]
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(session.resources))
    env.pop(CHILD_FLAG, None)
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    found = re.search(r"ENABLE_SECONDS ([0-9.]+)", done.stdout)
    check(found is not None, f"timing the add-on's start failed:\n{done.stdout[-2000:]}"
                             f"{done.stderr[-2000:]}")
    return float(found.group(1))


def test_installed(session):
    bpy = session.bpy
    check(MODULE in bpy.context.preferences.addons, "the add-on is not enabled")
    check(hasattr(bpy.ops.axisym, "detect_axis"), "the operators are not registered")
    module = sys.modules[MODULE]
    check(Path(module.__file__).resolve().is_relative_to(session.resources.resolve()),
          f"the add-on was imported from {module.__file__}, not from the installed zip")
    site = list(session.resources.glob("extensions/.local/lib/python*/site-packages"))
    check(site, "Blender did not extract the bundled wheels")
    for package in ("scipy", "igl"):
        check((site[0] / package).is_dir(), f"the bundled {package} wheel was not extracted")
    check(not (site[0] / "numpy").exists(), "numpy was bundled")
    # Enabling imports no core module, scipy or libigl: they are imported when needed.
    heavy = [name for name in sys.modules if name in ("scipy", "igl", "fast_simplification")
             or name.startswith(MODULE + ".core")]
    check(not heavy, f"enabling imported {heavy}")
    # What the add-on adds to each Blender start: importing and registering it, timed
    # in a fresh Blender on the same user folder (re-importing the add-on inside this
    # process leaves Blender 4.2 holding classes that crash it at exit).
    seconds = enable_seconds(session)
    print(f"    importing and registering the add-on took {seconds:.3f} s")
    check(seconds < 0.5, f"enabling took {seconds:.2f} s")
    for name in ("AXISYM_PT_axis", "AXISYM_PT_repair"):
        panel = getattr(bpy.types, name, None)
        check(panel is not None and panel.bl_category == "AxiSym", f"no panel {name}")
    # The panels draw only with a screen; their icon names can be checked here.
    icons = bpy.types.UILayout.bl_rna.functions["label"].parameters["icon"].enum_items.keys()
    source = Path(sys.modules[MODULE + ".axisym_addon.panel"].__file__).read_text()
    used = set(re.findall(r'icon="([A-Z_0-9]+)"', source))
    check(used and used <= set(icons), f"unknown icons in the panel: {used - set(icons)}")
    settings = bpy.context.scene.axisym
    for name in ("method", "descriptor", "seed", "mode", "make_repaired", "make_piece"):
        check(hasattr(settings, name), f"the panel has no setting {name!r}")


def test_detect_and_update(session):
    import numpy as np

    bpy = session.bpy
    session.new_scene()
    V, F, handle, axis = make_test_pot(session.args.seed, n_vertices=6000)
    A = world_pose(session.args.seed)
    obj = session.add_mesh("pot", V, F, A)
    local_before = vertex_coordinates(obj)
    attributes_before = sorted(a.name for a in obj.data.attributes)
    truth = axis.transformed(A)
    diag = diagonal(world_vertices(obj))

    result = bpy.ops.axisym.detect_axis()
    check(result == {"FINISHED"}, f"detect_axis returned {result}")
    empty = obj.axisym.axis_empty
    check(empty is not None and empty.type == "EMPTY" and empty.name == "pot_axis",
          "no Empty 'pot_axis' linked to the scan")
    check(empty.parent == obj, "the Empty is not parented to the scan")
    check(empty.empty_display_type == "SINGLE_ARROW", "the Empty is not a single arrow")
    found = empty_axis(empty)
    angle = found.angle_to(truth)
    offset = float(truth.distance_to_points(found.point[None])[0]) / diag
    print(f"    axis error {angle:.3f} deg, Empty {100 * offset:.3f} % of the diagonal off")
    check(angle <= 2.0, f"the Empty's direction is {angle:.2f} deg from the true axis")
    check(offset <= 0.01, f"the Empty is {100 * offset:.2f} % of the diagonal off the axis")
    # Stored in the scan's own coordinates: the local axis is the pot's own (+Y).
    from core.axis import Axis

    local = Axis(obj.axisym.direction, obj.axisym.point)
    check(local.angle_to(axis) <= 2.0, "the stored axis is not in the scan's coordinates")
    check(0.0 <= obj.axisym.confidence <= 1.0, "the confidence is not in [0, 1]")
    check(sorted(a.name for a in obj.data.attributes) == attributes_before and
          not obj.vertex_groups, "Detect added an attribute or a vertex group to the mesh")
    weights = support_weights(obj)
    check(not np.isnan(weights).any(), "some vertices are missing from the group")
    threshold = obj.axisym.support_threshold
    on_handle, on_body = weights[handle], weights[~handle]
    low = float(np.mean(on_handle < threshold))
    print(f"    support: handle mean {on_handle.mean():.2f} ({100 * low:.0f} % below "
          f"{threshold:.2f}), body mean {on_body.mean():.2f}")
    check(low >= 0.8, f"only {100 * low:.0f} % of the handle is below the support threshold")
    check(np.array_equal(vertex_coordinates(obj), local_before), "the vertices were modified")
    # The viewport heat map (drawn, not stored in the mesh) shows the stored support.
    overlay = sys.modules[MODULE + ".axisym_addon.overlay"]
    helpers = sys.modules[MODULE + ".axisym_addon.helpers"]
    positions, colours, triangles = overlay.heat_map_geometry(obj)
    check(np.allclose(positions, local_before, atol=1e-6) and len(triangles) == len(F),
          "the heat map is not drawn on the scan's own vertices")
    check(np.allclose(colours, helpers.heat_colors(weights)), "the heat map is not the support")
    check(colours[~handle, 0].mean() > colours[handle, 0].mean() + 0.3,
          "the heat map does not tell the handle from the body")
    check(bpy.context.scene.axisym.show_support, "the heat map is off by default")

    # The user tilts and shifts the axis: the confidence is stale until recomputed.
    from mathutils import Matrix

    axisym_scan = sys.modules[MODULE + ".axisym_addon.scan"]
    check(not axisym_scan.axis_is_stale(obj), "a fresh axis is marked stale")
    tilt = Matrix.Rotation(math.radians(15.0), 4, "X")
    empty.matrix_basis = empty.matrix_basis @ tilt
    bpy.context.view_layer.update()
    check(axisym_scan.axis_is_stale(obj), "moving the Empty did not mark the confidence stale")
    confidence = obj.axisym.confidence
    result = bpy.ops.axisym.update_support()
    check(result == {"FINISHED"}, f"update_support returned {result}")
    check(not axisym_scan.axis_is_stale(obj), "Recompute left the confidence stale")
    moved = support_weights(obj)
    change = float(np.mean(np.abs(moved - weights)))
    print(f"    after tilting the Empty 15 deg: support changed by {change:.3f}, confidence "
          f"{confidence:.2f} -> {obj.axisym.confidence:.2f}")
    check(change > 0.05, "moving the Empty hardly changed the support")
    check(obj.axisym.confidence < confidence - 0.1, "the confidence ignored the tilted axis")

    # Detecting again (with a script's parameters) reuses the Empty and the group.
    result = bpy.ops.axisym.detect_axis(seed=1, samples=300, descriptor="CURVATURE")
    check(result == {"FINISHED"}, f"detect_axis with parameters returned {result}")
    check(empty_axis(empty).angle_to(truth) <= 2.0, "the second detection is off")
    check([o.name for o in bpy.data.objects if o.type == "EMPTY"] == ["pot_axis"],
          "detecting again added a second Empty")
    check(not obj.vertex_groups, "detecting again added a vertex group")

    # Paint support turns the stored support into a vertex group to paint.
    stored = support_weights(obj)
    result = bpy.ops.axisym.paint_support()
    check(result == {"FINISHED"} and obj.mode == "WEIGHT_PAINT",
          "paint_support did not enter Weight Paint")
    check(obj.vertex_groups.active.name == "axisym_support", "the support group is not active")
    check(np.abs(support_weights(obj) - stored).max() <= 1e-3,
          "the painted group does not hold the stored support")
    bpy.ops.object.mode_set(mode="OBJECT")
    # Painted weights are the support from then on.
    obj.vertex_groups["axisym_support"].add(np.flatnonzero(handle).tolist(), 1.0, "REPLACE")
    axisym_ops = sys.modules[MODULE + ".axisym_addon.operators"]
    mask = axisym_ops.support_inputs(bpy.context, obj, 0.5)[0]["mask"]
    check(mask[handle].all(), "the painted weights are not the support")


def test_axis_belongs_to_the_scan(session):
    """Moved, rotated, scaled, renamed, duplicated: the axis, Recompute and Repair follow."""
    import numpy as np
    from mathutils import Matrix

    bpy = session.bpy
    session.new_scene()
    V, F, _, axis = make_test_pot(session.args.seed + 5, n_vertices=2000, handles=1)
    # A user's own Empty that happens to carry the name AxiSym would choose.
    theirs = bpy.data.objects.new("jar_axis", None)
    bpy.context.scene.collection.objects.link(theirs)
    theirs.location = (7.0, 8.0, 9.0)
    obj = session.add_mesh("jar", V, F)
    their_state = scene_state(bpy)["jar_axis"]
    check(bpy.ops.axisym.detect_axis() == {"FINISHED"}, "detect_axis failed")
    empty = obj.axisym.axis_empty
    check(empty != theirs and empty.name == "jar_axis.001", f"the Empty is {empty.name!r}")
    weights = support_weights(obj)
    share = float(np.mean(weights >= 0.5))

    # Move, rotate and scale the scan: the axis moves with it.
    A = world_pose(session.args.seed + 5)
    obj.matrix_world = Matrix(A.tolist())
    bpy.context.view_layer.update()
    truth = axis.transformed(A)
    check(empty_axis(empty).angle_to(truth) <= 2.0, "the Empty did not follow the scan")
    check(bpy.ops.axisym.update_support() == {"FINISHED"}, "update_support failed")
    moved_share = float(np.mean(support_weights(obj) >= 0.5))
    print(f"    support {100 * share:.0f} % before moving the scan, {100 * moved_share:.0f} % "
          "after")
    check(abs(moved_share - share) < 0.02, "moving the scan changed its support")
    check(float(np.mean(np.abs(support_weights(obj) - weights))) < 0.02,
          "moving the scan changed the support weights")

    # Renamed: Recompute and Repair still find the axis.
    obj.name = "jar renamed"
    check(bpy.ops.axisym.update_support() == {"FINISHED"}, "update_support after a rename")
    check(bpy.ops.axisym.repair(mode="REVOLVE") == {"FINISHED"}, "repair after a rename")
    fill = [o for o in bpy.data.objects if o.axisym.role == "FILL"]
    check(len(fill) == 1 and fill[0].parent == obj and fill[0].axisym.source == obj,
          "the fill is not parented to the renamed scan")

    # Duplicated (the copy shares the original's Empty pointer): the copy uses its own
    # stored axis under its own transform, and leaves the original's Empty alone.
    session.make_active(obj)
    bpy.ops.object.duplicate()
    copy = bpy.context.active_object
    check(copy != obj and copy.type == "MESH", "duplicate made no copy")
    B = np.eye(4)
    B[:3, :3] = np.array(Matrix.Rotation(math.radians(40.0), 3, "Z")) * 1.5
    B[:3, 3] = (3.0, -2.0, 1.0)
    copy.matrix_world = Matrix((B @ A).tolist())
    bpy.context.view_layer.update()
    empty_before = np.array(empty.matrix_world)
    check(bpy.ops.axisym.update_support() == {"FINISHED"}, "update_support on the copy")
    check(abs(float(np.mean(support_weights(copy) >= 0.5)) - share) < 0.02,
          "the copy's support is wrong")
    check(bpy.ops.axisym.repair(mode="REVOLVE") == {"FINISHED"}, "repair on the copy")
    copy_fill = [o for o in bpy.data.objects if o.axisym.role == "FILL" and o.parent == copy]
    check(len(copy_fill) == 1, "the copy's repair added no fill of its own")
    copy_truth = axis.transformed(B @ A)
    # The copy's fill is the original's carried along by the copy's transform.
    from scipy.spatial import cKDTree

    fill_V, _ = world_mesh(copy_fill[0])
    expected = world_mesh(fill[0])[0] @ B[:3, :3].T + B[:3, 3]
    gap = float(np.median(cKDTree(expected).query(fill_V)[0])) / diagonal(expected)
    check(gap < 0.01, f"the copy's fill is {100 * gap:.1f} % of its size off the copy")
    check(np.allclose(np.array(empty.matrix_world), empty_before) and empty.parent == obj,
          "working on the copy changed the original's Empty")
    check(bpy.ops.axisym.detect_axis() == {"FINISHED"}, "detect_axis on the copy")
    own = copy.axisym.axis_empty
    check(own is not None and own != empty and own.parent == copy,
          "the copy did not get an Empty of its own")
    check(empty_axis(own).angle_to(copy_truth) <= 2.0, "the copy's Empty is off")
    check(scene_state(bpy)["jar_axis"] == their_state, "the user's 'jar_axis' was touched")

    # A long name (Blender truncates names at 63 bytes): still one Empty per scan.
    session.make_active(obj)
    obj.name = "a" * 70
    # (Few samples: only the Empty matters here.)
    check(bpy.ops.axisym.detect_axis(samples=100) == {"FINISHED"}, "detect on a long name")
    check(bpy.ops.axisym.detect_axis(samples=100) == {"FINISHED"},
          "detect on a long name, again")
    check(sum(o.parent == obj and o.type == "EMPTY" for o in bpy.data.objects) == 1,
          "detecting a long-named scan twice added a second Empty")


def test_modifiers_and_undo(session):
    """Modifiers (a shift, a decimation), and what undo can be checked in background mode."""
    import numpy as np

    from core.axis import Axis

    bpy = session.bpy
    session.new_scene()
    V, F, handle, axis = make_test_pot(session.args.seed + 1)
    obj = session.add_mesh("moved", V, F)
    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    # A displacement without texture shifts the pot by +2 along X: the axis and the
    # support must come from the evaluated mesh.
    lift = obj.modifiers.new("lift", "DISPLACE")
    lift.direction, lift.mid_level, lift.strength = "X", 0.0, 2.0
    # As the panel's button calls it: in background mode invoke runs synchronously.
    check(bpy.ops.axisym.detect_axis("INVOKE_DEFAULT") == {"FINISHED"}, "detect_axis failed")
    M = np.array(obj.axisym.axis_empty.matrix_world)
    truth = Axis(axis.direction, axis.point + np.array([2.0, 0.0, 0.0]))
    offset = float(truth.distance_to_points(M[:3, 3][None])[0])
    check(offset <= 0.01 * diag, f"modifiers ignored: the axis is {offset:.3f} off")
    weights = support_weights(obj)
    check(weights[handle].mean() < 0.5 * weights[~handle].mean(),
          "the handle's support is not low on the displaced pot")

    # A decimation changes the vertex count: the support is still stored on every
    # vertex of the object, measured on the unmodified mesh.
    obj.modifiers.remove(lift)
    obj.modifiers.new("coarse", "DECIMATE").ratio = 0.5
    evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get()).data
    check(len(evaluated.vertices) < 0.6 * len(V), "the decimation did not take effect")
    check(bpy.ops.axisym.detect_axis() == {"FINISHED"}, "detect_axis failed when decimated")
    M = np.array(obj.axisym.axis_empty.matrix_world)
    check(Axis(M[:3, 2], M[:3, 3]).angle_to(axis) <= 2.0, "the decimated pot's axis is off")
    weights = support_weights(obj)
    check(len(weights) == len(V) and not np.isnan(weights).any(),
          "the support is not stored on every vertex of the object")
    check(weights[handle].mean() < 0.5 * weights[~handle].mean(),
          "the handle's support is not low on the undecimated vertices")
    for op in (bpy.types.AXISYM_OT_detect_axis, bpy.types.AXISYM_OT_update_support,
               bpy.types.AXISYM_OT_paint_support, bpy.types.AXISYM_OT_repair,
               bpy.types.AXISYM_OT_align_upright, bpy.types.AXISYM_OT_clear):
        check("UNDO" in op.bl_options, f"{op.bl_idname} does not push undo")
    # The long runs have no redo panel (it would rerun them on the main thread).
    for op in (bpy.types.AXISYM_OT_detect_axis, bpy.types.AXISYM_OT_repair):
        check("REGISTER" not in op.bl_options, f"{op.bl_idname} has a redo panel")
    # Blender keeps no undo stack in background mode (ed.undo cannot run), so undo
    # itself is not tested here: every operator registers an undo step, and all it adds
    # (an object, attribute, group, properties) is data Blender's undo restores.
    print("    note: no undo stack in background mode; checked the operators' UNDO flags")




def test_bad_input(session):
    import types

    import numpy as np

    bpy = session.bpy
    session.new_scene()
    session.make_active(None)
    check(not bpy.ops.axisym.detect_axis.poll(), "detect_axis runs without a mesh")

    marker = bpy.data.objects.new("marker", None)
    bpy.context.scene.collection.objects.link(marker)
    session.make_active(marker)
    check(not bpy.ops.axisym.detect_axis.poll(), "detect_axis runs on an Empty")
    # The panels on a non-mesh that carries AxiSym properties draw without an error.
    marker.axisym.has_axis = True
    marker.axisym.confidence = 0.9

    class Layout:
        """Stands in for the UI layout (background Blender draws no panels)."""

        def __init__(self):
            self.labels = []

        def __getattr__(self, name):
            def call(*args, **kwargs):
                if name == "label":
                    self.labels.append(kwargs.get("text", ""))
                return self
            return call

    panels = sys.modules[MODULE + ".axisym_addon.panel"]
    for cls in panels.classes:
        layout = Layout()
        cls.draw(types.SimpleNamespace(layout=layout), bpy.context)
    axis_panel = Layout()
    panels.AXISYM_PT_axis.draw(types.SimpleNamespace(layout=axis_panel), bpy.context)
    check(any("Select pot scans" in text for text in axis_panel.labels),
          f"the panel does not say what to do on a non-mesh: {axis_panel.labels}")

    session.add_mesh("nothing", np.zeros((0, 3)), [])
    expect_error(session, "no vertices")

    rng = np.random.default_rng(3)
    session.add_mesh("cloud", rng.normal(size=(500, 3)), [])
    expect_error(session, "no faces")

    obj = session.add_mesh("tiny", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 1, 2)])
    expect_error(session, "too small")
    check(not bpy.ops.axisym.update_support.poll(), "update_support runs without an axis")
    check(not bpy.ops.axisym.paint_support.poll(), "paint_support runs without a support")
    check(not bpy.ops.axisym.align_upright.poll(), "align_upright runs without an axis")
    check(not bpy.ops.axisym.export_piece.poll(), "export_piece runs without a piece")
    bpy.ops.object.mode_set(mode="EDIT")
    check(not bpy.ops.axisym.detect_axis.poll(), "detect_axis runs in Edit Mode")
    bpy.ops.object.mode_set(mode="OBJECT")
    check(obj.mode == "OBJECT", "could not leave Edit Mode")


def test_profile_with_a_screw_modifier(session):
    """A 0-face profile line made a vessel by a Screw modifier: the axis, no crash."""
    import numpy as np

    from core.axis import Axis

    bpy = session.bpy
    session.new_scene()
    t = np.linspace(0.0, 1.0, 40)
    radius = 0.3 + 0.25 * np.sin(np.pi * t) + 0.1 * t
    V = np.c_[radius, np.zeros_like(t), t]
    mesh = bpy.data.meshes.new("profile")
    mesh.from_pydata(V.tolist(), [(i, i + 1) for i in range(len(V) - 1)], [])
    obj = bpy.data.objects.new("profile", mesh)
    bpy.context.scene.collection.objects.link(obj)
    session.make_active(obj)
    screw = obj.modifiers.new("screw", "SCREW")
    screw.axis, screw.steps, screw.render_steps, screw.angle = "Z", 48, 48, math.radians(250.0)
    check(len(obj.data.polygons) == 0, "the profile has faces of its own")
    try:
        result = bpy.ops.axisym.detect_axis()
    except RuntimeError as err:
        message = str(err)
        check("Traceback" not in message and len(message.splitlines()) <= 2,
              f"not a one-line report: {message}")
        print(f"    screw profile: {message.strip()}")
        return
    check(result == {"FINISHED"}, f"detect_axis returned {result}")
    found = empty_axis(obj.axisym.axis_empty)
    check(found.angle_to(Axis([0, 0, 1], [0, 0, 0])) <= 2.0, "the screw's axis is off")
    weights = support_weights(obj)
    check(len(weights) == len(V) and not np.isnan(weights).any(),
          "the support is not stored on the profile's own vertices")
    print(f"    screw profile: axis {found.angle_to(Axis([0, 0, 1], [0, 0, 0])):.2f} deg off, "
          f"support mean {weights.mean():.2f} on the {len(V)} profile vertices")


def test_no_axis_found(session):
    """A box has no axis of revolution: the operator says so and adds nothing."""
    bpy = session.bpy
    session.new_scene()
    bpy.ops.mesh.primitive_cube_add()
    box = bpy.context.active_object
    box.scale = (1.0, 0.6, 0.3)
    box.modifiers.new("fine", "SUBSURF").subdivision_type = "SIMPLE"
    box.modifiers["fine"].levels = 4
    bpy.context.view_layer.update()
    before = scene_state(bpy)
    result = bpy.ops.axisym.detect_axis()
    check(result == {"CANCELLED"}, f"detect_axis returned {result} on a box")
    check(same_scene(before, scene_state(bpy)), "detect_axis added something without an axis")


def test_worker_process_runs(session):
    """The interactive path: core in a worker process, Esc, and the scan changed meanwhile."""
    import time

    import numpy as np

    bpy = session.bpy
    session.new_scene()
    V, F, _, axis = make_test_pot(session.args.seed + 2, n_vertices=2000, handles=1)
    A = world_pose(session.args.seed + 2)
    obj = session.add_mesh("threaded", V, F, A)
    before = scene_state(bpy)

    # Esc: the worker ends at once and nothing changes.
    run, _ = start_run(bpy)
    time.sleep(0.3)
    start = time.perf_counter()
    run.cancel()
    latency = time.perf_counter() - start
    check(run.job._process.poll() is not None, "the worker still runs after Esc")
    check(latency < 0.5, f"stopping the worker took {latency:.2f} s")
    status, reports = run.finish(bpy.context)
    check(status == {"CANCELLED"} and "cancelled" in reports[0][1], f"not cancelled: {reports}")
    check(same_scene(before, scene_state(bpy)), "a cancelled detection changed the scene")

    # Renamed during the run: the result still goes to the scan.
    run, _ = start_run(bpy)
    obj.name = "renamed"
    messages = follow(run)
    check(len(messages) >= 3, f"the progress hardly moved: {messages}")
    status, reports = run.finish(bpy.context)
    check(status == {"FINISHED"}, f"the run failed: {reports}")
    check(empty_axis(obj.axisym.axis_empty).angle_to(axis.transformed(A)) <= 2.0,
          "the worker's axis is off")

    # Recompute support and Repair through the worker.
    run, _ = start_run(bpy, "update_support")
    follow(run)
    status, reports = run.finish(bpy.context)
    check(status == {"FINISHED"}, f"the support run failed: {reports}")
    run, _ = start_run(bpy, "repair", mode="REVOLVE")
    follow(run)
    status, reports = run.finish(bpy.context)
    check(status == {"FINISHED"} and any(o.axisym.source == obj for o in bpy.data.objects),
          f"the repair run failed: {reports}")

    # Edit Mode during the run: nothing is written, one line says why.
    before = scene_state(bpy)
    weights = support_weights(obj)
    quick = {"samples": 60, "hypotheses": 60}  # only the run's end matters below
    run, _ = start_run(bpy, seed=3, **quick)
    bpy.ops.object.mode_set(mode="EDIT")
    follow(run)
    status, reports = run.finish(bpy.context)
    bpy.ops.object.mode_set(mode="OBJECT")
    check(status == {"CANCELLED"} and "Edit Mode" in reports[-1][1], f"reports: {reports}")
    check(scene_state(bpy) == before and np.array_equal(support_weights(obj), weights,
                                                         equal_nan=True),
          "a run that ended in Edit Mode changed the scan")

    # Deleted during the run: one line, nothing added.
    run, _ = start_run(bpy, **quick)
    bpy.data.objects.remove(obj)
    bpy.context.view_layer.update()
    before = scene_state(bpy)
    follow(run)
    status, reports = run.finish(bpy.context)
    check(status == {"CANCELLED"} and "deleted" in reports[-1][1], f"reports: {reports}")
    check(same_scene(before, scene_state(bpy)), "a run on a deleted scan changed the scene")

    # A crash of the worker is a one-line error.
    obj = session.add_mesh("crash", V, F)
    before = scene_state(bpy)
    run, _ = start_run(bpy)
    import os
    import signal

    time.sleep(0.3)
    os.kill(run.job._process.pid, signal.SIGKILL)
    follow(run)
    status, reports = run.finish(bpy.context)
    check(status == {"CANCELLED"} and "crashed" in reports[-1][1], f"reports: {reports}")
    check(same_scene(before, scene_state(bpy)), "a crashed run changed the scene")


def test_export_unchanged_after_detect(session):
    """Detect leaves the scan's colours and exports as they were."""
    import tempfile

    import numpy as np

    bpy = session.bpy
    session.new_scene()
    V, F, _, _ = make_test_pot(session.args.seed + 6, n_vertices=2000, handles=1)
    obj = session.add_mesh("painted", V, F)
    colours = obj.data.color_attributes.new("scan_rgb", "BYTE_COLOR", "POINT")
    rng = np.random.default_rng(0)
    colours.data.foreach_set("color", rng.uniform(size=4 * len(V)).astype(np.float32))
    plain = session.add_mesh("plain", V + 3.0, F)
    folder = Path(tempfile.mkdtemp(prefix="axisym-export-"))

    def export(name):
        files = {}
        for scan in (obj, plain):
            session.make_active(scan)
            path = folder / f"{scan.name}-{name}.ply"
            bpy.ops.wm.ply_export(filepath=str(path), export_selected_objects=True,
                                  export_colors="SRGB", apply_modifiers=True)
            files[scan.name] = path.read_bytes()
        return files

    try:
        before = export("before")
        active = obj.data.color_attributes.active_color_name
        render = obj.data.color_attributes.default_color_name
        session.select([obj, plain], obj)
        check(bpy.ops.axisym.detect_axis(samples=200) == {"FINISHED"}, "detect_axis failed")
        check(obj.axisym.has_axis and plain.axisym.has_axis, "the batch missed a scan")
        check(obj.data.color_attributes.active_color_name == active and
              obj.data.color_attributes.default_color_name == render,
              "Detect changed the active or rendered colour attribute")
        check(len(plain.data.color_attributes) == 0, "Detect added a colour attribute")
        after = export("after")
        for name in before:
            check(before[name] == after[name], f"the PLY export of '{name}' changed after Detect")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def test_align_upright(session):
    import numpy as np

    from core.axis import Axis

    bpy = session.bpy
    session.new_scene()
    V, F, _, _ = make_test_pot(session.args.seed + 7, n_vertices=3000, handles=1, kind="jar")
    A = world_pose(session.args.seed + 7)
    obj = session.add_mesh("upright", V, F, A)
    check(bpy.ops.axisym.detect_axis() == {"FINISHED"}, "detect_axis failed")
    before = vertex_coordinates(obj)
    check(bpy.ops.axisym.align_upright() == {"FINISHED"}, "align_upright failed")
    W = world_vertices(obj)
    found = empty_axis(obj.axisym.axis_empty)
    angle = found.angle_to(Axis([0, 0, 1], [0, 0, 0]))
    off = float(np.linalg.norm(found.point[:2])) / diagonal(W)
    base = V[:, 1] < 0.05  # the pot's own frame: base at height 0, rim at 1
    rim = V[:, 1] > 0.95
    print(f"    upright: axis {angle:.2f} deg from Z, {100 * off:.2f} % off the origin, "
          f"lowest z {W[:, 2].min():.2e}")
    check(angle <= 2.0 and off <= 0.01, "the axis is not on world Z")
    check(abs(W[:, 2].min()) < 1e-6 * diagonal(W), "the base does not stand at z = 0")
    check(W[base, 2].mean() < W[rim, 2].mean(), "the pot stands upside down")
    check(np.array_equal(vertex_coordinates(obj), before), "aligning changed the mesh")
    check("UNDO" in bpy.types.AXISYM_OT_align_upright.bl_options, "align does not push undo")


def test_clear(session):
    bpy = session.bpy
    session.new_scene()
    V, F, _, _ = make_test_pot(session.args.seed + 8, n_vertices=2000, handles=1)
    obj = session.add_mesh("cleared", V, F)
    untouched = scene_state(bpy)
    check(bpy.ops.axisym.detect_axis(samples=200) == {"FINISHED"}, "detect_axis failed")
    check(bpy.ops.axisym.repair(mode="REVOLVE") == {"FINISHED"}, "repair failed")
    fill = next(o for o in bpy.data.objects if o.axisym.role == "FILL")
    check(bpy.ops.axisym.clear() == {"FINISHED"}, "clear failed")
    check(fill.name in bpy.data.objects, "clear removed the repair output without being asked")
    state = scene_state(bpy)
    del state[fill.name]
    check(state == untouched, "clear left AxiSym data behind")
    check(bpy.ops.axisym.detect_axis(samples=200) == {"FINISHED"}, "detect after clear failed")
    check(bpy.ops.axisym.repair(mode="REVOLVE") == {"FINISHED"}, "repair failed")
    session.make_active(obj)
    check(bpy.ops.axisym.clear(with_outputs=True) == {"FINISHED"}, "clear failed")
    check(scene_state(bpy) == untouched, "clear with outputs left something behind")


def test_detect_on_selected_scans(session):
    """Three selected scans: one run, each its own axis."""
    bpy = session.bpy
    session.new_scene()
    scans = []
    for i, kind in enumerate(("vase", "jar", "bowl")):
        V, F, _, axis = make_test_pot(session.args.seed + 10 + i, n_vertices=2000, handles=0,
                                      kind=kind)
        A = world_pose(session.args.seed + 10 + i)
        scans.append((session.add_mesh(f"scan{i}", V, F, A), axis.transformed(A)))
    session.select([s for s, _ in scans], scans[1][0])
    run, _ = start_run(bpy, samples=250)
    messages = follow(run)
    check(any("(3/3)" in m for m in messages), f"no progress over the three scans: {messages}")
    status, reports = run.finish(bpy.context)
    check(status == {"FINISHED"} and "3 of 3" in reports[-1][1], f"reports: {reports}")
    for obj, truth in scans:
        empty = obj.axisym.axis_empty
        check(empty is not None and empty.parent == obj, f"'{obj.name}' has no Empty")
        angle = empty_axis(empty).angle_to(truth)
        check(angle <= 2.0, f"'{obj.name}' axis {angle:.2f} deg off")


def test_repair(session):
    """Detect, then repair a broken pot under a world transform: new objects in the gap."""
    import igl
    import numpy as np

    from core.meshutil import is_watertight
    from devtools import synthetic

    bpy = session.bpy
    session.new_scene()
    rng = np.random.default_rng(session.args.seed + 3)
    intact = synthetic.make_pot("vase", rng=rng, n_vertices=5000, handles=1)
    broken = synthetic.break_pot(intact, fragments=1, size=0.2, rng=rng)
    A = world_pose(session.args.seed + 3)
    obj = session.add_mesh("jug", broken.V, broken.F, A)
    truth_V = intact.V @ A[:3, :3].T + A[:3, 3]
    left_V = broken.V @ A[:3, :3].T + A[:3, 3]
    diag = float(np.linalg.norm(truth_V.max(axis=0) - truth_V.min(axis=0)))

    def gap_share(X):
        """Shares of X on the intact surface, and of those away from what is left."""
        on_truth = np.sqrt(igl.point_mesh_squared_distance(X, truth_V, intact.F)[0]) < 0.02 * diag
        away = np.sqrt(igl.point_mesh_squared_distance(X, left_V, broken.F)[0]) > 0.01 * diag
        return float(on_truth.mean()), float((on_truth & away).mean())

    check(not bpy.ops.axisym.repair.poll(), "repair runs before the axis is detected")
    check(bpy.ops.axisym.detect_axis() == {"FINISHED"}, "detect_axis failed")
    original = vertex_coordinates(obj), scene_state(bpy)["jug"]
    check(bpy.context.scene.axisym.mode == "AUTO", "the panel's repair mode is not Auto")
    result = bpy.ops.axisym.repair(make_repaired=True, make_piece=True)  # the panel's Auto
    check(result == {"FINISHED"}, f"repair returned {result}")
    names = {"fill": "AxiSym fill", "repaired": "AxiSym repaired", "piece": "AxiSym piece"}
    for role, material in names.items():
        made = bpy.data.objects.get(f"jug_{role}")
        check(made is not None and made.type == "MESH", f"no mesh object 'jug_{role}'")
        check(len(made.data.polygons) > 100, f"'jug_{role}' is (nearly) empty")
        check(made.active_material is not None and made.active_material.name == material,
              f"'jug_{role}' does not have the material '{material}'")
        check(made.axisym.source == obj and made.parent == obj,
              f"'jug_{role}' is not linked and parented to its scan")
        check(np.allclose(np.array(made.matrix_world), np.array(obj.matrix_world)),
              f"'jug_{role}' is not placed with the scan's transform")
    fill_V, _ = world_mesh(bpy.data.objects["jug_fill"])
    on_truth, in_gap = gap_share(fill_V)
    print(f"    auto fill: {len(fill_V)} vertices, {100 * on_truth:.0f} % on the intact "
          f"surface, {100 * in_gap:.0f} % in the gap")
    check(on_truth > 0.9, f"only {100 * on_truth:.0f} % of the fill is on the intact surface")
    check(in_gap > 0.5, f"only {100 * in_gap:.0f} % of the fill is in the gap")
    _, rep_F = world_mesh(bpy.data.objects["jug_repaired"])
    check(len(rep_F) > len(broken.F), "the repaired object holds less than the scan")
    # The generated pot is a closed solid: with its break bridged all round, so is the scan.
    check(is_watertight(rep_F), "the repaired object is not the scan stitched to its fill")
    piece_V, piece_F = world_mesh(bpy.data.objects["jug_piece"])
    check(is_watertight(piece_F), "the piece is not watertight")
    check(gap_share(piece_V)[0] > 0.5, "the piece is not where the pot is missing")
    check(np.array_equal(vertex_coordinates(obj), original[0]), "the original was modified")
    check(scene_state(bpy)["jug"] == original[1], "the original's layers were changed")

    # Export piece (STL) and profile (SVG): whole files, nothing else in the folder.
    import tempfile

    folder = Path(tempfile.mkdtemp(prefix="axisym-export-"))
    try:
        check(bpy.ops.axisym.export_piece(filepath=str(folder / "piece.stl")) == {"FINISHED"},
              "export_piece failed")
        saved_V, saved_F = igl.read_triangle_mesh(str(folder / "piece.stl"))
        check(len(saved_F) == len(piece_F), "the STL does not hold the piece's triangles")
        check(np.abs(saved_V.min(axis=0) - piece_V.min(axis=0)).max() < 1e-4 * diag and
              np.abs(saved_V.max(axis=0) - piece_V.max(axis=0)).max() < 1e-4 * diag,
              "the STL is not the piece in world coordinates")
        check(bpy.ops.axisym.export_profile(filepath=str(folder / "jug.svg")) == {"FINISHED"},
              "export_profile failed")
        text = (folder / "jug.svg").read_text()
        check("<svg" in text and text.rstrip().endswith("</svg>"), "the SVG is not whole")
        check(sorted(p.name for p in folder.iterdir()) == ["jug.svg", "piece.stl"],
              f"the exports left other files: {sorted(p.name for p in folder.iterdir())}")
        # A folder that does not exist: a one-line error, no file.
        expect_error(session, "does not exist", "export_piece",
                     filepath=str(folder / "missing" / "piece.stl"))
    finally:
        shutil.rmtree(folder, ignore_errors=True)

    # Again in revolve mode: the outputs are replaced.
    before = sorted(o.name for o in bpy.data.objects)
    check(bpy.ops.axisym.repair(mode="REVOLVE") == {"FINISHED"}, "revolve repair failed")
    check(sorted(o.name for o in bpy.data.objects) == before, "repairing again added objects")
    fill = bpy.data.objects["jug_fill"]
    check(fill["axisym_mode"] == "revolve", "the fill was not replaced by the revolve's")
    untilted_V, untilted_F = world_mesh(fill)
    on_truth, in_gap = gap_share(untilted_V)
    print(f"    revolve fill: {100 * on_truth:.0f} % on the intact surface, "
          f"{100 * in_gap:.0f} % in the gap")
    check(on_truth > 0.85 and in_gap > 0.5, "the revolve fill is not in the gap")

    # The user's adjustment of the Empty counts: a tilted axis gives another fill (the
    # profile is taken about it; the fill's fit to the scan then follows the wall it
    # continues, so it need not be worse).
    from mathutils import Matrix

    empty = obj.axisym.axis_empty
    empty.matrix_basis = empty.matrix_basis @ Matrix.Rotation(math.radians(10.0), 4, "X")
    bpy.context.view_layer.update()
    check(bpy.ops.axisym.repair(mode="REVOLVE") == {"FINISHED"}, "repair after tilting failed")
    tilted_V = world_mesh(bpy.data.objects["jug_fill"])[0]
    same = np.sqrt(igl.point_mesh_squared_distance(tilted_V, untilted_V, untilted_F)[0]) \
        < 1e-3 * diag
    print(f"    tilted revolve fill: {100 * same.mean():.0f} % on the untilted one")
    check(same.mean() < 0.5, f"tilting the Empty did not change the fill "
                             f"({100 * same.mean():.0f} % on the untilted one)")
    check(np.array_equal(vertex_coordinates(obj), original[0]), "the original was modified")

    # The outputs move with the scan.
    fill_before = world_mesh(bpy.data.objects["jug_fill"])[0]
    obj.matrix_world = Matrix.Translation((1.0, 2.0, 3.0)) @ obj.matrix_world
    bpy.context.view_layer.update()
    shifted = world_mesh(bpy.data.objects["jug_fill"])[0] - fill_before
    check(np.allclose(shifted, [1.0, 2.0, 3.0], atol=1e-4), "the fill did not move with the scan")


def test_repair_bad_input(session):
    import numpy as np

    from devtools import synthetic

    bpy = session.bpy
    session.new_scene()
    rng = np.random.default_rng(session.args.seed + 4)
    pot = synthetic.break_pot(synthetic.make_pot("jar", rng=rng, n_vertices=4000), size=0.2,
                              rng=rng)
    obj = session.add_mesh("plain", pot.V, pot.F)
    check(not bpy.ops.axisym.repair.poll(), "repair runs before Detect")

    check(bpy.ops.axisym.detect_axis() == {"FINISHED"}, "detect_axis failed")
    weights = support_weights(obj)
    check(bpy.ops.axisym.paint_support() == {"FINISHED"}, "paint_support failed")
    bpy.ops.object.mode_set(mode="OBJECT")
    obj.vertex_groups["axisym_support"].add(list(range(len(pot.V))), 0.0, "REPLACE")
    expect_error(session, "paint the support first", "repair")
    obj.vertex_groups["axisym_support"].add(
        np.flatnonzero(weights >= 0.5).tolist(), 1.0, "REPLACE")

    check(bpy.ops.axisym.repair() == {"FINISHED"}, "repair failed")
    # A name taken by another object is left alone.
    taken = bpy.data.objects["plain_fill"]
    taken.name = "kept"
    user = bpy.data.objects.new("plain_fill", bpy.data.meshes.new("theirs"))
    bpy.context.scene.collection.objects.link(user)
    theirs = scene_state(bpy)["plain_fill"]
    session.make_active(obj)
    check(bpy.ops.axisym.repair() == {"FINISHED"}, "repair failed")
    check(scene_state(bpy)["plain_fill"] == theirs, "the repair touched an object it did not make")
    check(taken.axisym.source == obj and "plain_fill.001" not in bpy.data.objects,
          "the repair did not reuse its own output")




def test_measurements(session):
    """Measure a posed cup of known size in millimetre scene units."""
    import numpy as np

    sys.path.insert(0, str(ROOT / "tests"))
    from solids import cylinder_cup

    bpy = session.bpy
    session.new_scene()
    units = bpy.context.scene.unit_settings
    units.system, units.scale_length, units.length_unit = "METRIC", 0.001, "MILLIMETERS"
    cup = cylinder_cup(n_theta=64, step=0.02)
    A = world_pose(session.args.seed)
    k = float(np.cbrt(np.linalg.det(A[:3, :3])))
    obj = session.add_mesh("cup", cup.V * 100.0, cup.F, A)  # 100 BU = 100 mm across
    before = vertex_coordinates(obj)
    axisym_scan = sys.modules[MODULE + ".axisym_addon.scan"]
    axisym_scan.store_axis(obj, cup.axis.direction, cup.axis.point * 100.0, 1.0, 0.5)
    check(bpy.ops.axisym.measure(refits=2) == {"FINISHED"}, "measure did not finish")
    # Stored in metres and litres: the cup is 100 k mm across in the world.
    check(obj["axisym_measure_units"] == "m", "the unit is not metres")
    rim = obj["axisym_rim_diameter_outer"]
    pm = obj["axisym_rim_diameter_outer_pm"]
    print(f"    rim diameter {rim * 1000:.2f} mm +/- {pm * 1000:.2f} (true {100 * k:.2f})")
    check(abs(rim - 0.1 * k) <= 0.01 * 0.1 * k, f"rim diameter {rim} m, not {0.1 * k} m")
    capacity = obj["axisym_capacity"]
    true_capacity = cup.truth["capacity"] * (100 * k) ** 3 * 1e-6
    check(abs(capacity - true_capacity) <= 0.03 * true_capacity,
          f"capacity {capacity} l, not {true_capacity} l")
    check(obj["axisym_rim_diameter_outer_pm"] > 0, "no +/- on the rim diameter")
    check(obj["axisym_parts"] == "rim, body, base", f"parts {obj['axisym_parts']}")
    check("axisym_neck_diameter" not in obj and obj["axisym_neck_diameter_reason"],
          "a cylinder has no neck, and the reason should say so")
    up = np.array(obj["axisym_up"])
    check(np.allclose(up, A[:3, :3] @ [0, 1, 0] / k, atol=1e-6), "up is not base to rim")
    check(np.array_equal(vertex_coordinates(obj), before), "the vertices were modified")
    panel = bpy.types.AXISYM_PT_measurements
    check(panel.bl_parent_id == "AXISYM_PT_axis", "the Measurements box is not in the panel")
    format_figure = sys.modules[MODULE + ".axisym_addon.measurements"].format_figure
    text = format_figure(bpy.context.scene, obj, "rim_diameter_outer")
    check(text is not None and "mm" in text and "\u00b1" in text,
          f"the panel shows the rim as {text!r}, not in mm with a +/-")
    # Without a detected axis the operator refuses, and says why.
    session.make_active(session.add_mesh("bare", cup.V, cup.F))
    try:
        bpy.ops.axisym.measure(refits=0)
    except RuntimeError as err:
        check("detect" in str(err).lower(), f"the error does not say to detect: {err}")
    else:
        raise AssertionError("measure ran without an axis")



TESTS = [test_installed, test_detect_and_update, test_axis_belongs_to_the_scan,
         test_modifiers_and_undo, test_bad_input, test_profile_with_a_screw_modifier,
         test_no_axis_found, test_worker_process_runs, test_export_unchanged_after_detect,
         test_align_upright, test_clear, test_detect_on_selected_scans, test_repair,
         test_repair_bad_input, test_measurements]


def run_checks(args):
    sys.path.insert(0, str(ROOT))
    session = Session(args)
    failures = 0
    try:
        session.install()
        for test in TESTS:
            start = time.perf_counter()
            try:
                test(session)
            except Exception:
                failures += 1
                print(f"FAIL {test.__name__}")
                traceback.print_exc()
            else:
                print(f"ok   {test.__name__} ({time.perf_counter() - start:.1f} s)")
    except Exception:
        failures += 1
        traceback.print_exc()
    finally:
        session.disable()
    print(f"{len(TESTS)} checks, {failures} failed")
    return 1 if failures else 0


def main():
    args = script_args()
    if CHILD_FLAG not in os.environ:
        return relaunch(args)
    return run_checks(args)


if __name__ == "__main__":
    status = main()
    sys.stdout.flush()
    sys.exit(status)
