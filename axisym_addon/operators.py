"""Operators: detect the axis, recompute the support from the Empty, paint it, repair.

They only move data between Blender and `core`: every computation is core's.
Everything is done in world space on the evaluated mesh (object transform and
modifiers applied); the mesh's own data is never changed, only an attribute,
a vertex group, custom properties and the axis Empty are added, and the
repair's results are new objects beside it.
"""

import time
import traceback

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty
from mathutils import Matrix

from ..core.axis import Axis
from ..core.descriptors import DESCRIPTORS
from ..core.detect import DEFAULT_PARAMETERS, METHODS, detect_axis
from ..core.progress import Cancelled
from ..core.repair import mode_defaults, repair
from ..core.support import symmetric_support
from . import helpers

# The support as weights (Weight Paint, read by the repair) and as heat-map colours.
# The names differ on purpose: Blender 4.5 resolves a material's attribute name to a
# vertex group first, and its renderer crashes on a colour attribute sharing a
# vertex group's name.
SUPPORT_GROUP = "axisym_support"
SUPPORT_COLORS = "axisym_support_color"

DESCRIPTOR_LABELS = {
    "iks": ("IKS", "Heat diffusion in local domains (the paper's choice)"),
    "hks": ("HKS", "Heat kernel signature"),
    "wks": ("WKS", "Wave kernel signature"),
    "curvature": ("Curvature", "Principal curvatures at several scales"),
}
DESCRIPTOR_ITEMS = [("DEFAULT", "Method's own", "The descriptor of the chosen method")] + [
    (name.upper(), *DESCRIPTOR_LABELS.get(name, (name, name))) for name in DESCRIPTORS
]


def _load_method_parameters(operator, _context):
    """Switching the method in the redo panel loads that method's parameters."""
    params = METHODS[operator.method.lower()]
    for name in helpers.DETECT_PARAMETERS:
        setattr(operator, name, params[name])


def axis_empty_name(obj):
    return f"{obj.name}_axis"


def mesh_problem(context):
    """Why no AxiSym operator can run on the active object, or None."""
    obj = context.active_object
    if obj is None:
        return "Select a mesh object first: there is no active object"
    if obj.type != "MESH":
        return f"The active object '{obj.name}' is a {obj.type.lower()}, not a mesh"
    if obj.mode == "EDIT":
        return "Leave Edit Mode first (Tab): the mesh is being edited"
    if obj.mode not in ("OBJECT", "WEIGHT_PAINT", "VERTEX_PAINT"):
        mode = obj.mode.replace("_", " ").title()
        return f"Switch to Object Mode first: '{obj.name}' is in {mode} Mode"
    if obj.library is not None or obj.data.library is not None:
        return f"'{obj.name}' is linked from another file and cannot be annotated"
    return None


def find_axis_empty(obj):
    """The Empty showing the axis of `obj`, or None; ValueError if the name is taken."""
    found = bpy.data.objects.get(axis_empty_name(obj))
    if found is not None and found.type != "EMPTY":
        raise ValueError(
            f"an object named '{found.name}' exists and is not an Empty: rename it first"
        )
    return found


def axis_problem(obj):
    """Why `obj` has no axis Empty to work from, or None."""
    found = bpy.data.objects.get(axis_empty_name(obj))
    if found is None or found.type != "EMPTY":
        return f"Detect the axis first: there is no Empty '{axis_empty_name(obj)}'"
    return None


def _world_arrays(mesh, matrix):
    """World positions (n, 3) and triangles (m, 3) of a Blender mesh under `matrix`."""
    V = np.empty(3 * len(mesh.vertices), dtype=np.float64)
    mesh.vertices.foreach_get("co", V)
    mesh.calc_loop_triangles()
    F = np.empty(3 * len(mesh.loop_triangles), dtype=np.int64)
    mesh.loop_triangles.foreach_get("vertices", F)
    return helpers.to_world(V.reshape(-1, 3), np.array(matrix)), F.reshape(-1, 3)


def evaluated_world_mesh(context, obj):
    """World-space V (n, 3) and triangles F (m, 3) of `obj` with its modifiers applied."""
    obj_eval = obj.evaluated_get(context.evaluated_depsgraph_get())
    try:
        return _world_arrays(obj_eval.to_mesh(), obj_eval.matrix_world)
    finally:
        obj_eval.to_mesh_clear()


def own_world_mesh(obj):
    """World V (n, 3) and F (m, 3) of the object's own mesh, without its modifiers."""
    return _world_arrays(obj.data, obj.matrix_world)


def support_mesh(context, obj):
    """World mesh (V, F) with one vertex per vertex of `obj`, to measure the support on.

    The evaluated mesh when the modifiers keep the vertices (a deform);
    otherwise the object's own mesh, since the support is stored on its vertices.
    """
    V, F = evaluated_world_mesh(context, obj)
    return (V, F) if len(V) == len(obj.data.vertices) else own_world_mesh(obj)


def write_support(obj, values, threshold):
    """Store support `values` (n,) as a heat-map colour attribute and a vertex group."""
    mesh = obj.data
    attr = mesh.attributes.get(SUPPORT_COLORS)
    if attr is not None and (attr.domain != "POINT" or attr.data_type != "FLOAT_COLOR"):
        mesh.attributes.remove(attr)
        attr = None
    if attr is None:
        attr = mesh.color_attributes.new(SUPPORT_COLORS, "FLOAT_COLOR", "POINT")
    attr.data.foreach_set("color", helpers.heat_colors(values).ravel())
    mesh.color_attributes.active_color = attr
    mesh.update()

    group = obj.vertex_groups.get(SUPPORT_GROUP) or obj.vertex_groups.new(name=SUPPORT_GROUP)
    for weight, indices in helpers.weight_levels(values):
        group.add(indices.tolist(), weight, "REPLACE")
    obj.vertex_groups.active_index = group.index
    obj["axisym_support_threshold"] = float(threshold)


def place_axis_empty(context, obj, axis, V):
    """Create or move the single-arrow Empty whose local +Z is `axis`, near `V` (n, 3)."""
    empty = find_axis_empty(obj)
    if empty is None:
        empty = bpy.data.objects.new(axis_empty_name(obj), None)
    if not empty.users_collection:
        collections = obj.users_collection or (context.scene.collection,)
        collections[0].objects.link(empty)
    empty.parent = None
    empty.empty_display_type = "SINGLE_ARROW"
    diag = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    empty.empty_display_size = 0.75 * diag
    anchor = helpers.anchor_on_axis(axis.direction, axis.point, V)
    empty.matrix_world = Matrix(helpers.axis_matrix(axis.direction, anchor).tolist())
    return empty


def store_axis(obj, direction, point):
    obj["axisym_direction"] = [float(x) for x in direction]
    obj["axisym_point"] = [float(x) for x in point]


def describe(direction, point):
    d = ", ".join(f"{x:.3f}" for x in direction)
    p = ", ".join(f"{x:.3g}" for x in point)
    return f"direction ({d}), point ({p})"


def set_solid_attribute_colour(context):
    """Show colour attributes in the current Solid view (interactive use only)."""
    space = context.space_data
    if space is not None and space.type == "VIEW_3D" and space.shading.type == "SOLID":
        space.shading.color_type = "VERTEX"


class WorkerOperator:
    """The interactive run shared by AxiSym's long operators (a mix-in).

    `invoke` starts core in a worker thread (`helpers.BackgroundJob`) and a
    modal timer shows its progress in the status bar; Esc cancels between
    core's stages. In background mode and from scripts `invoke` runs
    `execute` synchronously. A subclass provides `execute`, `_start_job`
    (False after reporting why not) and `_collect_job` (on the main thread,
    after the worker ended: returns the operator's status), and may override
    `_show_result` (interactive display after success).
    """

    def _job_outcome(self, task, verb, nothing_done):
        """The finished worker's (object, result), or None after reporting why not.

        `task` names the work in messages ("Repair"), `verb` what was attempted
        on the object ("repair"), `nothing_done` what a cancel leaves.
        """
        try:
            result = self._job.outcome()
        except Cancelled:
            self.report({"INFO"}, f"{task} cancelled: {nothing_done}")
            return None
        except ValueError as err:
            self.report({"ERROR"}, f"Cannot {verb} '{self._object_name}': {err}")
            return None
        except Exception as err:  # a bug: say so in the UI, keep the traceback in the console
            traceback.print_exception(err)
            self.report({"ERROR"}, f"{task} failed unexpectedly: {err!r}")
            return None
        obj = bpy.data.objects.get(self._object_name)
        if obj is None or obj.type != "MESH":
            self.report({"ERROR"}, f"'{self._object_name}' was removed during the {task.lower()}")
            return None
        return obj, result

    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        if not self._start_job(context):
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, 100)
        context.window.cursor_modal_set("WAIT")
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self._job.cancel()
            return {"RUNNING_MODAL"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}  # the user can keep navigating the view
        context.window_manager.progress_update(int(100 * self._job.fraction))
        note = "cancelling..." if self._job.cancelled else "Esc to cancel"
        context.workspace.status_text_set(
            f"AxiSym: {self._job.message} ({100 * self._job.fraction:.0f} %), {note}"
        )
        if not self._job.done:
            return {"RUNNING_MODAL"}
        self._stop_feedback(context)
        status = self._collect_job(context)
        if status == {"FINISHED"}:
            self._show_result(context)
        return status

    def cancel(self, context):
        """Blender ends the modal run (a file is loaded, Blender quits): stop the worker."""
        self._job.cancel()
        self._stop_feedback(context)

    def _stop_feedback(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)
        context.window.cursor_modal_restore()

    def _show_result(self, context):
        """After a successful interactive run: nothing more by default."""


class AXISYM_OT_detect_axis(WorkerOperator, bpy.types.Operator):
    """Find the axis of revolution of the active mesh and the region that shares it"""

    bl_idname = "axisym.detect_axis"
    bl_label = "Detect axis"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (Blender reads a plain set)

    method: EnumProperty(
        name="Method",
        description="Switching loads the method's parameters below",
        items=[
            ("DEFAULT", "Default", "The paper's method, refined on the support, with a confidence"),
            ("PAPER", "Paper", "Exactly the published method and its parameters (slower)"),
        ],
        default="DEFAULT",
        update=_load_method_parameters,
    )
    descriptor: EnumProperty(
        name="Descriptor",
        description="Surface function used to match points around the axis",
        items=DESCRIPTOR_ITEMS,
        default="DEFAULT",
    )
    samples: IntProperty(
        name="Samples", description="Farthest-point samples, one circle each",
        default=DEFAULT_PARAMETERS["samples"], min=10, soft_max=5000,
    )
    k: IntProperty(
        name="Neighbours (k)", description="Most similar points searched per sample",
        default=DEFAULT_PARAMETERS["k"], min=3, soft_max=1000,
    )
    hypotheses: IntProperty(
        name="RANSAC circles", description="Random circles tried per sample",
        default=DEFAULT_PARAMETERS["hypotheses"], min=1, soft_max=5000,
    )
    ransac_threshold: FloatProperty(
        name="RANSAC threshold", description="Inlier distance, fraction of the diagonal",
        default=DEFAULT_PARAMETERS["ransac_threshold"], min=1e-5, max=0.2, precision=4,
        step=0.01,
    )
    orientation_alpha: FloatProperty(
        name="Orientation alpha", description="Largest spread of an orientation cluster",
        default=DEFAULT_PARAMETERS["orientation_alpha"], min=0.0, max=1.0, precision=4,
        step=0.01,
    )
    orientation_beta: FloatProperty(
        name="Orientation beta", description="Smallest distance between orientation clusters",
        default=DEFAULT_PARAMETERS["orientation_beta"], min=0.0, max=1.0, precision=4,
        step=0.01,
    )
    orientation_min_size: IntProperty(
        name="Orientation K", description="Fewest circles in an orientation cluster",
        default=DEFAULT_PARAMETERS["orientation_min_size"], min=1,
    )
    axial_alpha: FloatProperty(
        name="Axial alpha", description="Largest spread of an axis cluster (fraction of diagonal)",
        default=DEFAULT_PARAMETERS["axial_alpha"], min=0.0, precision=3, step=0.1,
    )
    axial_beta: FloatProperty(
        name="Axial beta",
        description="Smallest distance between axis clusters (fraction of diagonal)",
        default=DEFAULT_PARAMETERS["axial_beta"], min=0.0, precision=3, step=0.1,
    )
    axial_min_size: IntProperty(
        name="Axial K", description="Fewest circles in an axis cluster",
        default=DEFAULT_PARAMETERS["axial_min_size"], min=1,
    )
    support_lambda: FloatProperty(
        name="Support band", description="Support distance to a circle, fraction of the diagonal",
        default=DEFAULT_PARAMETERS["support_lambda"], min=1e-4, max=0.2, precision=4, step=0.01,
    )
    seed: IntProperty(name="Seed", description="Random seed: same seed, same axis", default=0,
                      min=0)

    @classmethod
    def poll(cls, context):
        problem = mesh_problem(context)
        if problem:
            cls.poll_message_set(problem)
        return problem is None

    def _prepare(self, context):
        """(object, evaluated world V, F) or None after reporting why not."""
        obj = context.active_object
        try:
            find_axis_empty(obj)
        except ValueError as err:
            self.report({"ERROR"}, str(err).capitalize())
            return None
        V, F = evaluated_world_mesh(context, obj)
        if len(V) == 0:
            self.report({"ERROR"}, f"'{obj.name}' has no vertices: nothing to analyse")
            return None
        return obj, V, F

    def _core_parameters(self):
        return helpers.detect_parameters(self, self.properties.is_property_set)

    def execute(self, context):
        prepared = self._prepare(context)
        if prepared is None:
            return {"CANCELLED"}
        obj, V, F = prepared
        start = time.perf_counter()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            result = detect_axis(V, F, progress=lambda f, _: wm.progress_update(int(100 * f)),
                                 **self._core_parameters())
        except ValueError as err:
            self.report({"ERROR"}, f"Cannot analyse '{obj.name}': {err}")
            return {"CANCELLED"}
        except Exception as err:  # a bug: say so in the UI, keep the traceback in the console
            traceback.print_exception(err)
            self.report({"ERROR"}, f"Axis detection failed unexpectedly: {err!r}")
            return {"CANCELLED"}
        finally:
            wm.progress_end()
        return self._finish(context, obj, V, result, time.perf_counter() - start)

    def _start_job(self, context):
        """Start core's detection in a worker thread on a copy of the mesh; False if not."""
        prepared = self._prepare(context)
        if prepared is None:
            return False
        obj, V, F = prepared
        self._object_name = obj.name
        self._V = V
        self._start = time.perf_counter()
        self._job = helpers.BackgroundJob(
            detect_axis, V, F, cancel_error=Cancelled, **self._core_parameters()
        ).start()
        return True

    def _collect_job(self, context):
        """On the main thread, after the worker ended: write its result or report why not."""
        outcome = self._job_outcome("Axis detection", "analyse", "nothing was changed")
        if outcome is None:
            return {"CANCELLED"}
        obj, result = outcome
        return self._finish(context, obj, self._V, result, time.perf_counter() - self._start)

    def _show_result(self, context):
        set_solid_attribute_colour(context)

    def _finish(self, context, obj, V, result, seconds):
        """Write what core found onto `obj`; V (n, 3) is the world mesh it analysed."""
        if result.axis is None:
            self.report(
                {"WARNING"},
                f"No axis of revolution found on '{obj.name}': {result.reason}. "
                "Nothing was added.",
            )
            return {"CANCELLED"}
        axis = result.axis
        values, threshold = result.support, result.support_threshold
        note = ""
        if len(V) != len(obj.data.vertices):
            # Modifiers changed the vertex count: measure the support on the object's own
            # vertices, where it is stored (as they are without the modifiers).
            note = " Modifiers change the vertex count: support measured without them."
            own_V, own_F = own_world_mesh(obj)
            support = symmetric_support(
                own_V, axis, F=own_F, lam=result.parameters["support_lambda"],
                measure=result.parameters["support_measure"], threshold=threshold)
            values = support.values
        write_support(obj, values, threshold)
        empty = place_axis_empty(context, obj, axis, V)
        store_axis(obj, axis.direction, axis.point)
        obj["axisym_confidence"] = float(result.confidence)
        share = float(np.mean(np.asarray(values) >= threshold))
        self.report(
            {"INFO"},
            f"Axis of '{obj.name}': {describe(axis.direction, axis.point)}, "
            f"confidence {result.confidence:.2f}, support {100 * share:.0f} % of vertices, "
            f"{seconds:.1f} s. Shown by '{empty.name}'.{note}",
        )
        return {"FINISHED"}


class AXISYM_OT_update_support(bpy.types.Operator):
    """Recompute the symmetric support from the axis Empty (after moving or rotating it)"""

    bl_idname = "axisym.update_support"
    bl_label = "Recompute support"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (Blender reads a plain set)

    support_lambda: FloatProperty(
        name="Support band", description="Support distance to a circle, fraction of the diagonal",
        default=DEFAULT_PARAMETERS["support_lambda"], min=1e-4, max=0.2, precision=4, step=0.01,
    )

    @classmethod
    def poll(cls, context):
        problem = mesh_problem(context) or axis_problem(context.active_object)
        if problem:
            cls.poll_message_set(problem)
        return problem is None

    def execute(self, context):
        obj = context.active_object
        try:
            direction, point = helpers.axis_from_matrix(np.array(find_axis_empty(obj).matrix_world))
            V, F = support_mesh(context, obj)
            support = symmetric_support(
                V, Axis(direction, point), F=F, lam=self.support_lambda,
                measure=DEFAULT_PARAMETERS["support_measure"],
                threshold=DEFAULT_PARAMETERS["support_threshold"])
        except ValueError as err:
            self.report({"ERROR"}, f"Cannot recompute the support of '{obj.name}': {err}")
            return {"CANCELLED"}
        write_support(obj, support.values, support.threshold)
        store_axis(obj, direction, point)
        self.report(
            {"INFO"},
            f"Support of '{obj.name}' for {describe(direction, point)}: "
            f"{100 * float(np.mean(support.mask)):.0f} % of vertices",
        )
        return {"FINISHED"}


class AXISYM_OT_paint_support(bpy.types.Operator):
    """Paint the support in Weight Paint: weight 1 adds a region, weight 0 removes it"""

    bl_idname = "axisym.paint_support"
    bl_label = "Paint support"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (Blender reads a plain set)

    @classmethod
    def poll(cls, context):
        problem = mesh_problem(context)
        if problem is None and SUPPORT_GROUP not in context.active_object.vertex_groups:
            problem = f"Detect the axis first: there is no '{SUPPORT_GROUP}' vertex group"
        if problem:
            cls.poll_message_set(problem)
        return problem is None

    def execute(self, context):
        obj = context.active_object
        obj.vertex_groups.active_index = obj.vertex_groups[SUPPORT_GROUP].index
        if obj.mode != "WEIGHT_PAINT":
            bpy.ops.object.mode_set(mode="WEIGHT_PAINT")
        self.report(
            {"INFO"},
            f"Painting '{SUPPORT_GROUP}': weight 1 marks symmetric regions, 0 excludes them "
            f"(threshold {obj.get('axisym_support_threshold', 0.5):.2f})",
        )
        return {"FINISHED"}


# Viewport (Solid) and render colours of what the repair adds, linear RGB.
REPAIR_MATERIALS = {
    "fill": ("AxiSym fill", (0.62, 0.20, 0.08)),  # terracotta
    "repaired": ("AxiSym repaired", (0.55, 0.50, 0.42)),  # unfired clay
    "piece": ("AxiSym piece", (0.05, 0.30, 0.45)),  # blue-green, apart from both
}
ROTATE_DEFAULTS = mode_defaults("rotate")
REVOLVE_DEFAULTS = mode_defaults("revolve")


def support_weights(obj):
    """Weights (n,) of every vertex of `obj` in the support group, NaN where not in it."""
    index = obj.vertex_groups[SUPPORT_GROUP].index
    weights = np.full(len(obj.data.vertices), np.nan)
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group == index:
                weights[v.index] = g.weight
    return weights


def repair_material(role):
    """The shared material of a repair output (created on first use)."""
    name, colour = REPAIR_MATERIALS[role]
    material = bpy.data.materials.get(name)
    if material is None:
        material = bpy.data.materials.new(name)
        material.diffuse_color = (*colour, 1.0)
        material.use_nodes = True
        shader = material.node_tree.nodes.get("Principled BSDF")
        if shader is not None:
            shader.inputs["Base Color"].default_value = (*colour, 1.0)
            shader.inputs["Roughness"].default_value = 0.8
    return material


def add_result_object(context, source, role, V, F, mode):
    """A new object `<source>_<role>` with mesh (V (n, 3), F (m, 3)) in world space.

    An earlier output of the same role for the same source is replaced (its mesh
    swapped); any other object of that name is left alone and the new one is
    numbered by Blender.
    """
    name = f"{source.name}_{role}"
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(np.asarray(V, dtype=float).tolist(), [],
                     np.asarray(F, dtype=np.int64).tolist())
    mesh.validate()
    mesh.materials.append(repair_material(role))
    obj = bpy.data.objects.get(name)
    if obj is not None and obj.get("axisym_repair_of") == source.name and obj.type == "MESH":
        old = obj.data
        obj.data = mesh
        if old.users == 0:
            bpy.data.meshes.remove(old)
    else:
        obj = bpy.data.objects.new(name, mesh)
        collections = source.users_collection or (context.scene.collection,)
        collections[0].objects.link(obj)
    obj.matrix_world = Matrix.Identity(4)  # core works in world space
    obj["axisym_repair_of"] = source.name
    obj["axisym_mode"] = mode
    return obj


class AXISYM_OT_repair(WorkerOperator, bpy.types.Operator):
    """Complete the missing part of the active mesh around its axis, as new objects"""

    bl_idname = "axisym.repair"
    bl_label = "Repair"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (Blender reads a plain set)

    mode: EnumProperty(
        name="Mode",
        items=[
            ("ROTATE", "Rotate", "Rotated copies of the support blended by non-rigid ICP "
             "(the paper): keeps the pot's own irregularity"),
            ("REVOLVE", "Revolve", "The profile revolved into an ideal vessel: also restores a "
             "base or rim missing all round"),
        ],
        default="ROTATE",
    )
    make_repaired: BoolProperty(
        name="Repaired object", default=False,
        description="Also add '<name>_repaired': the original with the fill (rotate) or the "
                    "revolved solid (revolve)",
    )
    make_piece: BoolProperty(
        name="Missing piece", default=False,
        description="Also add '<name>_piece': the missing part as a watertight solid, for 3D "
                    "printing",
    )
    support_threshold: FloatProperty(
        name="Support threshold", default=0.5, min=0.0, max=1.0,
        description="Vertices whose 'axisym_support' weight reaches this are symmetric",
    )
    max_copies: IntProperty(
        name="Most copies", default=ROTATE_DEFAULTS["max_copies"], min=1, soft_max=36,
        description="Most rotated copies placed (they are chosen to cover what is missing)",
    )
    max_distance: FloatProperty(
        name="Blend reach", default=ROTATE_DEFAULTS["max_distance"], min=1e-4, max=0.2,
        precision=4, step=0.01,
        description="Non-rigid ICP ignores matches farther than this fraction of the diagonal",
    )
    blend: BoolProperty(
        name="Blend (non-rigid ICP)", default=ROTATE_DEFAULTS["blend"],
        description="Blend each copy onto the surface; off places rigid copies",
    )
    segments: IntProperty(
        name="Segments", default=0, min=0, soft_max=720,
        description="Angular steps of the revolved solid (0: from the mesh's edge length)",
    )
    complete_base: BoolProperty(
        name="Complete the base", default=REVOLVE_DEFAULTS["complete_base"],
        description="Add a flat base if the support does not reach the base",
    )
    seed: IntProperty(name="Seed", description="Random seed: same seed, same repair", default=0,
                      min=0)

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        problem = mesh_problem(context) or axis_problem(obj)
        if problem is None and SUPPORT_GROUP not in obj.vertex_groups:
            problem = f"Detect the axis first: there is no '{SUPPORT_GROUP}' vertex group"
        if problem:
            cls.poll_message_set(problem)
        return problem is None

    def draw(self, _context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "mode", expand=True)
        for name in ("make_repaired", "make_piece", "support_threshold",
                     *helpers.REPAIR_OPTIONS[self.mode.lower()], "seed"):
            layout.prop(self, name)

    def _prepare(self, context):
        """(object, world V, F, axis, support mask) or None after reporting why not."""
        obj = context.active_object
        try:
            empty = find_axis_empty(obj)
            if empty is None:
                raise ValueError(axis_problem(obj))
            direction, point = helpers.axis_from_matrix(np.array(empty.matrix_world))
        except ValueError as err:
            self.report({"ERROR"}, f"Cannot repair '{obj.name}': {err}")
            return None
        if len(obj.data.vertices) == 0:
            self.report({"ERROR"}, f"'{obj.name}' has no vertices: nothing to repair")
            return None
        # The support is stored on the object's own vertices: use the evaluated mesh
        # only if the modifiers keep them.
        V, F = support_mesh(context, obj)
        mask = helpers.support_mask(support_weights(obj), self.support_threshold)
        if not mask.any():
            self.report({"ERROR"}, f"No vertex of '{obj.name}' has a support weight of "
                        f"{self.support_threshold:.2f} or more: paint the support first")
            return None
        return obj, V, F, Axis(direction, point), mask

    def execute(self, context):
        prepared = self._prepare(context)
        if prepared is None:
            return {"CANCELLED"}
        obj, V, F, axis, mask = prepared
        start = time.perf_counter()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            result = repair(V, F, axis, mask,
                            progress=lambda f, _: wm.progress_update(int(100 * f)),
                            **helpers.repair_parameters(self))
        except ValueError as err:
            self.report({"ERROR"}, f"Cannot repair '{obj.name}': {err}")
            return {"CANCELLED"}
        except Exception as err:  # a bug: say so in the UI, keep the traceback in the console
            traceback.print_exception(err)
            self.report({"ERROR"}, f"Repair failed unexpectedly: {err!r}")
            return {"CANCELLED"}
        finally:
            wm.progress_end()
        return self._finish(context, obj, result, time.perf_counter() - start)

    def _start_job(self, context):
        """Start core's repair in a worker thread on copies of the arrays; False if not."""
        prepared = self._prepare(context)
        if prepared is None:
            return False
        obj, V, F, axis, mask = prepared
        self._object_name = obj.name
        self._start = time.perf_counter()
        self._job = helpers.BackgroundJob(repair, V, F, axis, mask, cancel_error=Cancelled,
                                          **helpers.repair_parameters(self)).start()
        return True

    def _collect_job(self, context):
        """On the main thread, after the worker ended: add the results or report why not."""
        outcome = self._job_outcome("Repair", "repair", "nothing was added")
        if outcome is None:
            return {"CANCELLED"}
        obj, result = outcome
        return self._finish(context, obj, result, time.perf_counter() - self._start)

    def _finish(self, context, obj, result, seconds):
        """Add the fill (and the repaired object and piece if asked) beside `obj`."""
        if len(result.fill[1]) == 0:
            self.report({"WARNING"}, f"Nothing is missing from '{obj.name}' around its axis: "
                        "nothing was added")
            return {"CANCELLED"}
        added = [add_result_object(context, obj, "fill", *result.fill, result.mode)]
        if self.make_repaired:
            added.append(add_result_object(context, obj, "repaired", *result.repaired,
                                           result.mode))
        note = ""
        if self.make_piece:
            if len(result.piece[1]):
                added.append(add_result_object(context, obj, "piece", *result.piece,
                                               result.mode))
            else:
                note = " No printable piece: what is missing is thinner than the voxels."
        if result.coverage is not None:
            note = (f", coverage {100 * result.coverage[0]:.0f} % -> "
                    f"{100 * result.coverage[1]:.0f} %") + note
        self.report(
            {"INFO"},
            f"Repaired '{obj.name}' ({result.mode}): fill of {len(result.fill[1])} triangles"
            f"{note}; added {', '.join(repr(o.name) for o in added)} in {seconds:.1f} s",
        )
        return {"FINISHED"}


classes = (AXISYM_OT_detect_axis, AXISYM_OT_update_support, AXISYM_OT_paint_support,
           AXISYM_OT_repair)
