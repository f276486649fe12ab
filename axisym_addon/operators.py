"""Operators: detect, recompute the support, paint it, repair, align, export, clear.

They only move data between Blender and `core` (through `tasks`): every
computation is core's. Geometry goes to core in world space (object
transform and modifiers applied); what comes back is stored in the scan's
own coordinates (`scan`). The scan's mesh is never changed: AxiSym adds a
vertex group, its `axisym` properties, an axis Empty and repair outputs
parented to it, and "Clear AxiSym data" removes them.

Interactively, the computation runs in a worker process (`jobs`) while a
modal timer shows its progress; Esc stops it at once. From scripts and in
background mode `execute` runs it synchronously. Nothing here imports core
at import time: enabling the extension stays fast.
"""

import inspect
import time
import traceback

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper
from mathutils import Matrix

from . import helpers, jobs, scan, tasks
from .properties import DESCRIPTOR_ITEMS, METHOD_ITEMS, MODE_ITEMS

# Recompute support (support and confidence) took 0.14 s at 9.4k vertices and 0.26 s at
# 18k (2 shared cores, x86_64): above this the interactive run goes to the worker process.
SUPPORT_IN_PROCESS_VERTICES = 10_000

# Viewport (Solid) and render colours of what the repair adds, linear RGB.
REPAIR_MATERIALS = {
    "FILL": ("AxiSym fill", (0.62, 0.20, 0.08)),  # terracotta
    "REPAIRED": ("AxiSym repaired", (0.55, 0.50, 0.42)),  # unfired clay
    "PIECE": ("AxiSym piece", (0.05, 0.30, 0.45)),  # blue-green, apart from both
}


class Run:
    """One computation on scans: gathered on the main thread, computed, written back.

    Parameters
    ----------
    title : str
        Names the work in messages ("Axis detection").
    task : str
        A name of `tasks.TASKS`.
    arrays, params
        The task's input.
    apply : callable
        `apply(context, meta, arrays)` -> (status, reports) on the main thread
        after the task ended; finds its objects again by `session_uid` (they
        may have been renamed or deleted meanwhile).
    nothing_done : str
        What a cancel or failure leaves ("nothing was changed").
    """

    def __init__(self, title, task, arrays, params, apply, nothing_done):
        self.title, self.task, self.apply, self.nothing_done = title, task, apply, nothing_done
        self.arrays, self.params = arrays, params
        self.job = None
        self._result = None
        self._error = None

    def start(self):
        """Start the worker process; returns self."""
        self.job = jobs.ProcessJob(self.task, self.arrays, self.params).start()
        self.arrays = None
        return self

    def compute_here(self, window_manager=None):
        """Run the task in this process (scripts, background mode)."""
        wm = window_manager
        if wm is not None:
            wm.progress_begin(0, 100)
        try:
            self._result = tasks.run_task(
                self.task, self.arrays, self.params,
                progress=None if wm is None else lambda f, _: wm.progress_update(int(100 * f)))
        except ValueError as err:
            self._error = err
        except Exception as err:  # a bug: say so in one line, keep the traceback in the console
            traceback.print_exception(err)
            self._error = jobs.JobError(repr(err))
        finally:
            if wm is not None:
                wm.progress_end()
        self.arrays = None

    @property
    def done(self):
        return self.job is None or self.job.done

    @property
    def fraction(self):
        return 1.0 if self.job is None else self.job.fraction

    @property
    def message(self):
        return "done" if self.job is None else self.job.message

    def cancel(self):
        if self.job is not None:
            self.job.cancel()

    def finish_steps(self, context):
        """Write the result back in steps (a generator; one step per modal tick).

        Its return value (`StopIteration.value`) is (status, [(level, message), ...]).
        """
        try:
            if self.job is not None:
                meta, arrays = self.job.outcome()
            elif self._error is not None:
                raise self._error
            else:
                meta, arrays = self._result
        except jobs.Cancelled:
            return {"CANCELLED"}, [("INFO", f"{self.title} cancelled: {self.nothing_done}")]
        except ValueError as err:
            return {"CANCELLED"}, [("ERROR", f"{self.title}: {err}; {self.nothing_done}")]
        except jobs.JobError as err:
            return {"CANCELLED"}, [("ERROR", f"{self.title} failed: {err}; "
                                             f"{self.nothing_done}")]
        try:
            outcome = self.apply(context, meta, arrays)
            if inspect.isgenerator(outcome):
                outcome = yield from outcome
        finally:
            if self.job is not None:
                self.job.close()
        return outcome

    def finish(self, context):
        """Write the result back at once: (status, [(level, message), ...])."""
        steps = self.finish_steps(context)
        while True:
            try:
                next(steps)
            except StopIteration as end:
                return end.value


def scan_identity(obj):
    """(session uid, name, vertex count) of a scan, for `gone_problem` once a run ends."""
    return obj.session_uid, obj.name, len(obj.data.vertices)


def gone_problem(uid, name, n_vertices, during):
    """(object, None) if the scan is still there unchanged, else (None, why not)."""
    obj = scan.find_object(uid)
    if obj is None or obj.type != "MESH":
        return None, f"'{name}' was deleted during the {during}: nothing was written"
    if obj.mode == "EDIT":
        return None, (f"'{obj.name}' was put in Edit Mode during the {during}: nothing was "
                      "written (leave Edit Mode and run it again)")
    if len(obj.data.vertices) != n_vertices:
        return None, (f"'{obj.name}' was edited during the {during}: nothing was written "
                      "(run it again)")
    return obj, None


def describe(direction, point):
    d = ", ".join(f"{x:.3f}" for x in direction)
    p = ", ".join(f"{x:.3g}" for x in point)
    return f"direction ({d}), point ({p})"


def settings(context):
    return context.scene.axisym


def panel_choice(prop, name, **options):
    """An operator property that `from_panel` takes from the panel unless a script sets it."""
    return prop(name=name, description="Unset: the panel's choice", **options)


def from_panel(operator, context, names):
    """Operator values of `names`, from the panel's settings where a script did not set them."""
    panel = settings(context)
    return {name: getattr(operator, name) if operator.properties.is_property_set(name)
            else getattr(panel, name) for name in names}


def _report_problem(cls, problem):
    if problem:
        cls.poll_message_set(problem)
    return problem is None


class WorkerOperator:
    """The run shared by AxiSym's long operators (a mix-in).

    A subclass provides `_gather(context)`: a `Run`, or None after reporting
    why not. `execute` computes it here; `invoke` (interactive) hands it to a
    worker process and follows it with a modal timer; Esc cancels at once.
    """

    def _use_worker(self, run):
        """True if an interactive run should go to the worker process (default: always)."""
        return True

    def execute(self, context):
        run = self._gather(context)
        if run is None:
            return {"CANCELLED"}
        run.compute_here(context.window_manager)
        return self._end(context, run)

    def _end(self, context, run):
        status, reports = run.finish(context)
        for level, message in reports:
            self.report({level}, message)
        return status

    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        run = self._gather(context)
        if run is None:
            return {"CANCELLED"}
        if not self._use_worker(run):
            run.compute_here(context.window_manager)
            return self._end(context, run)
        self._run = run.start()
        self._writing = None
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, 100)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        run = self._run
        if self._writing is None and event.type == "ESC" and event.value == "PRESS":
            run.cancel()
            self._stop_feedback(context)
            return self._end(context, run)
        if event.type != "TIMER":
            return {"PASS_THROUGH"}  # the user can keep working meanwhile
        if self._writing is None:
            context.window_manager.progress_update(int(100 * run.fraction))
            context.workspace.status_text_set(
                f"AxiSym: {run.message} ({100 * run.fraction:.0f} %), Esc to cancel")
            if not run.done:
                return {"PASS_THROUGH"}
            self._writing = run.finish_steps(context)
        # The result is written one step per tick (one object each), so that no
        # tick blocks the interface for long.
        try:
            next(self._writing)
            return {"RUNNING_MODAL"}
        except StopIteration as end:
            status, reports = end.value
        self._stop_feedback(context)
        for level, message in reports:
            self.report({level}, message)
        return status

    def cancel(self, context):
        """Blender ends the modal run (a file is loaded, Blender quits): stop the worker."""
        self._run.cancel()
        self._stop_feedback(context)

    def _stop_feedback(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        if context.workspace is not None:  # None while Blender quits
            context.workspace.status_text_set(None)


def detect_targets(context):
    """The meshes Detect works on: the selected ones, the active one first."""
    active = context.active_object
    found = [active] if active is not None and active.type == "MESH" else []
    found += [o for o in context.selected_objects if o.type == "MESH" and o != active]
    return found


class SupportBand:
    """The support band setting of the operators that measure the support (a mixin)."""

    support_lambda: FloatProperty(
        name="Support band", default=helpers.DETECT_DEFAULTS["support_lambda"], min=1e-4,
        max=0.2, precision=4, description="Support distance to a circle, fraction of the diagonal")


class PanelSeed:
    """The seed of the operators that take the panel's seed unless a script sets one (a mixin)."""

    seed: IntProperty(name="Seed", default=0, min=0, description="Unset: the panel's seed")


class AXISYM_OT_detect_axis(SupportBand, PanelSeed, WorkerOperator, bpy.types.Operator):
    """Find the axis of revolution of the selected meshes and the region that shares it"""

    bl_idname = "axisym.detect_axis"
    bl_label = "Detect axis"
    # No redo panel: it would rerun the detection on the main thread. The settings
    # live in the AxiSym panel.
    bl_options = {"UNDO"}  # noqa: RUF012 (Blender reads a plain set)

    method: panel_choice(EnumProperty, "Method", items=METHOD_ITEMS, default="DEFAULT")
    descriptor: panel_choice(EnumProperty, "Descriptor", items=DESCRIPTOR_ITEMS,
                             default="DEFAULT")
    samples: IntProperty(name="Samples", default=helpers.DETECT_DEFAULTS["samples"], min=10,
                         description="Farthest-point samples, one circle each")
    k: IntProperty(name="Neighbours (k)", default=helpers.DETECT_DEFAULTS["k"], min=3,
                   description="Most similar points searched per sample")
    hypotheses: IntProperty(name="RANSAC circles", min=1,
                            default=helpers.DETECT_DEFAULTS["hypotheses"],
                            description="Random circles tried per sample")
    ransac_threshold: FloatProperty(
        name="RANSAC threshold", default=helpers.DETECT_DEFAULTS["ransac_threshold"],
        min=1e-5, max=0.2, precision=4, description="Inlier distance, fraction of the diagonal")
    orientation_alpha: FloatProperty(
        name="Orientation alpha", default=helpers.DETECT_DEFAULTS["orientation_alpha"],
        min=0.0, max=1.0, precision=4, description="Largest spread of an orientation cluster")
    orientation_beta: FloatProperty(
        name="Orientation beta", default=helpers.DETECT_DEFAULTS["orientation_beta"],
        min=0.0, max=1.0, precision=4,
        description="Smallest distance between orientation clusters")
    orientation_min_size: IntProperty(
        name="Orientation K", default=helpers.DETECT_DEFAULTS["orientation_min_size"], min=1,
        description="Fewest circles in an orientation cluster")
    axial_alpha: FloatProperty(
        name="Axial alpha", default=helpers.DETECT_DEFAULTS["axial_alpha"], min=0.0,
        precision=3, description="Largest spread of an axis cluster (fraction of diagonal)")
    axial_beta: FloatProperty(
        name="Axial beta", default=helpers.DETECT_DEFAULTS["axial_beta"], min=0.0, precision=3,
        description="Smallest distance between axis clusters (fraction of diagonal)")
    axial_min_size: IntProperty(name="Axial K", min=1,
                                default=helpers.DETECT_DEFAULTS["axial_min_size"],
                                description="Fewest circles in an axis cluster")

    @classmethod
    def poll(cls, context):
        problem = None
        if not detect_targets(context):
            problem = scan.scan_problem(context.active_object) or "Select a mesh object first"
        elif len(detect_targets(context)) == 1:
            problem = scan.scan_problem(detect_targets(context)[0])
        return _report_problem(cls, problem)

    def _gather(self, context):
        """A Run detecting the axis of every usable target, or None after reporting why not."""
        targets, problems, arrays = [], [], {}
        for obj in detect_targets(context):
            problem = scan.scan_problem(obj)
            if problem is None:
                V, F, M = scan.evaluated_mesh(context, obj)
                if len(V) == 0:
                    problem = f"'{obj.name}' has no vertices: nothing to analyse"
            if problem is not None:
                problems.append(problem)
                continue
            i = len(targets)
            arrays.update(scan.task_arrays(V, F, M, str(i)))
            if len(V) != len(obj.data.vertices):
                arrays.update(scan.task_arrays(*scan.own_mesh(obj), f"own{i}"))
            targets.append(scan_identity(obj))
        if not targets:
            self.report({"ERROR"}, problems[0] if problems else "Select a mesh object first")
            return None
        for problem in problems:
            self.report({"WARNING"}, f"Skipped: {problem}")
        chosen = from_panel(self, context, ("method", "descriptor", "seed"))
        is_set = self.properties.is_property_set
        params = helpers.detect_parameters({**chosen, **{
            name: getattr(self, name) for name in helpers.DETECT_PARAMETERS}}, is_set)
        title = "Axis detection"
        return Run(title, "detect", arrays,
                   {"count": len(targets), "names": [t[1] for t in targets], "detect": params},
                   lambda c, meta, out: apply_detection(c, targets, meta, out),
                   "nothing was changed")


def apply_detection(context, targets, meta, arrays):
    """Write each scan's detected axis and support: (status, reports)."""
    reports, written = [], 0
    for i, ((uid, name, n_vertices), entry) in enumerate(zip(targets, meta["scans"],
                                                            strict=True)):
        obj, problem = gone_problem(uid, name, n_vertices, "detection")
        if problem is None and "error" in entry:
            problem = f"Cannot analyse '{name}': {entry['error']}"
        if problem is not None:
            reports.append(("ERROR", problem))
            continue
        if not entry["found"]:
            reports.append(("WARNING", f"No axis of revolution found on '{obj.name}': "
                                       f"{entry['reason']}. Nothing was added."))
            continue
        M = np.array(obj.matrix_world)
        direction, point = helpers.axis_to_local(entry["direction"], entry["point"], M)
        support = arrays.get(f"support{i}")
        if support is not None:
            scan.write_support(obj, support)
        scan.store_axis(obj, direction, point, entry["confidence"], entry["threshold"])
        empty = scan.place_axis_empty(context, obj, direction, point)
        written += 1
        share = "" if support is None else \
            f", support {100 * float(np.mean(support >= entry['threshold'])):.0f} % of vertices"
        note = f" Note: {entry['note']}." if entry["note"] else ""
        found = describe(entry["direction"], entry["point"])
        reports.append(("INFO", f"Axis of '{obj.name}': {found}, "
                                f"confidence {entry['confidence']:.2f}{share}, "
                                f"{entry['seconds']:.1f} s. Shown by '{empty.name}'.{note}"))
    context.view_layer.update()
    if len(targets) > 1:
        # A batch: one scan's problem is a warning, not a failure of the others.
        reports = [("WARNING" if level == "ERROR" else level, text) for level, text in reports]
        level = "INFO" if written else "ERROR"
        reports.append((level, f"Detected the axis of {written} of {len(targets)} scans"))
    return ({"FINISHED"} if written else {"CANCELLED"}), reports


def support_problem(obj):
    """Why the scan `obj` has no support to work from; None when it has one."""
    if not scan.has_support(obj):
        return f"Detect the axis first: '{obj.name}' has no support"
    return None


def active_scan_problem(context, need_support=False):
    obj = context.active_object
    problem = scan.scan_problem(obj) or scan.axis_problem(obj)
    if problem is None and need_support:
        problem = support_problem(obj)
    return problem


class NeedsSupport:
    """Mixin poll of the operators that work from the active scan's axis and support."""

    @classmethod
    def poll(cls, context):
        return _report_problem(cls, active_scan_problem(context, need_support=True))


class AXISYM_OT_update_support(SupportBand, WorkerOperator, bpy.types.Operator):
    """Recompute the symmetric support and confidence from the axis Empty (after moving it)"""

    bl_idname = "axisym.update_support"
    bl_label = "Recompute support"
    bl_options = {"UNDO"}  # noqa: RUF012 (Blender reads a plain set)


    @classmethod
    def poll(cls, context):
        return _report_problem(cls, active_scan_problem(context))

    def _use_worker(self, run):
        return len(run.arrays["V"]) > SUPPORT_IN_PROCESS_VERTICES

    def _gather(self, context):
        obj = context.active_object
        try:
            local = scan.local_axis(obj)
            direction, point = helpers.axis_to_world(*local, np.array(obj.matrix_world))
        except ValueError as err:
            self.report({"ERROR"}, f"Cannot recompute the support of '{obj.name}': {err}")
            return None
        arrays = scan.task_arrays(*scan.support_mesh(context, obj))
        uid, name, n_vertices = scan_identity(obj)

        def apply(context, meta, arrays):
            target, problem = gone_problem(uid, name, n_vertices, "support computation")
            if problem is not None:
                return {"CANCELLED"}, [("ERROR", problem)]
            scan.write_support(target, arrays["support"])
            confidence = meta["confidence"]
            if confidence is None:
                confidence = target.axisym.confidence
            scan.store_axis(target, *local, confidence, meta["threshold"])
            return {"FINISHED"}, [("INFO", f"Support of '{target.name}' for "
                                           f"{describe(direction, point)}: "
                                           f"{100 * meta['share']:.0f} % of vertices, "
                                           f"confidence {confidence:.2f}")]

        params = {"axis_direction": direction.tolist(), "axis_point": point.tolist(),
                  "support_lambda": self.support_lambda,
                  "support_measure": helpers.SUPPORT_MEASURE,
                  "support_threshold": helpers.SUPPORT_THRESHOLD}
        return Run("Support", "support", arrays, params, apply, "nothing was changed")


class AXISYM_OT_paint_support(bpy.types.Operator):
    """Paint the support in Weight Paint: weight 1 adds a region, weight 0 removes it"""

    bl_idname = "axisym.paint_support"
    bl_label = "Paint support"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (Blender reads a plain set)

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        problem = scan.scan_problem(obj) or support_problem(obj)
        return _report_problem(cls, problem)

    def execute(self, context):
        obj = context.active_object
        obj.vertex_groups.active_index = scan.make_support_group(obj).index
        if obj.mode != "WEIGHT_PAINT":
            bpy.ops.object.mode_set(mode="WEIGHT_PAINT")
        self.report({"INFO"}, f"Painting '{scan.SUPPORT_GROUP}': weight 1 marks symmetric "
                    f"regions, 0 excludes them (threshold {obj.axisym.support_threshold:.2f})")
        return {"FINISHED"}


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


def support_inputs(context, obj, threshold):
    """A task's arrays (mesh and support `mask` (n,)) and world axis (direction, point).

    Raises ValueError when there is no axis or no vertex reaches `threshold`.
    """
    local = scan.local_axis(obj)
    direction, point = helpers.axis_to_world(*local, np.array(obj.matrix_world))
    if len(obj.data.vertices) == 0:
        raise ValueError(f"'{obj.name}' has no vertices")
    weights = scan.support_weights(obj)
    if weights is None:
        raise ValueError(f"'{obj.name}' has no support (detect its axis again)")
    mask = helpers.support_mask(weights, threshold)
    if not mask.any():
        raise ValueError(f"no vertex of '{obj.name}' has a support weight of {threshold:.2f} "
                         "or more: paint the support first")
    return {**scan.task_arrays(*scan.support_mesh(context, obj)), "mask": mask}, direction, point


def support_task(operator, context, threshold, doing):
    """The active scan, the arrays and the axis parameters of a task on its support.

    Returns (obj, arrays, params), or None after reporting why the scan cannot
    be worked on (`doing` completes "Cannot ... '<name>'", e.g. "repair").
    """
    obj = context.active_object
    try:
        arrays, direction, point = support_inputs(context, obj, threshold)
    except ValueError as err:
        operator.report({"ERROR"}, f"Cannot {doing} '{obj.name}': {err}")
        return None
    return obj, arrays, {"axis_direction": direction.tolist(), "axis_point": point.tolist()}


class AXISYM_OT_repair(NeedsSupport, PanelSeed, WorkerOperator, bpy.types.Operator):
    """Complete the missing part of the active mesh around its axis, as new objects"""

    bl_idname = "axisym.repair"
    bl_label = "Repair"
    bl_options = {"UNDO"}  # noqa: RUF012 (Blender reads a plain set)

    mode: panel_choice(EnumProperty, "Mode", items=MODE_ITEMS, default="AUTO")
    make_repaired: panel_choice(BoolProperty, "Repaired object", default=False)
    make_piece: panel_choice(BoolProperty, "Missing piece", default=False)
    support_threshold: FloatProperty(
        name="Support threshold", default=0.5, min=0.0, max=1.0,
        description="Vertices whose support reaches this are symmetric")
    max_copies: IntProperty(
        name="Most copies", default=helpers.REPAIR_DEFAULTS["rotate"]["max_copies"], min=1,
        description="Most rotated copies placed (they are chosen to cover what is missing)")
    max_distance: FloatProperty(
        name="Blend reach", default=helpers.REPAIR_DEFAULTS["rotate"]["max_distance"],
        min=1e-4, max=0.2, precision=4,
        description="Non-rigid ICP ignores matches farther than this fraction of the diagonal")
    blend: BoolProperty(name="Blend (non-rigid ICP)",
                        default=helpers.REPAIR_DEFAULTS["rotate"]["blend"],
                        description="Blend each copy onto the surface; off places rigid copies")
    segments: IntProperty(
        name="Segments", default=0, min=0,
        description="Angular steps of the revolved solid (0: from the mesh's edge length)")
    complete_base: BoolProperty(
        name="Complete the base", default=helpers.REPAIR_DEFAULTS["revolve"]["complete_base"],
        description="Infer a base lost all round: the lowest wall continued down its curve "
                    "and closed by a floor (its height is a guess)")
    fit_to_surface: BoolProperty(
        name="Fit to the surface",
        default=helpers.REPAIR_DEFAULTS["revolve"]["fit_to_surface"],
        description="Move the profile's fill to meet the surface beside the break, where the "
                    "pot is not quite round; off keeps the idealised profile")

    def _gather(self, context):
        found = support_task(self, context, self.support_threshold, "repair")
        if found is None:
            return None
        obj, arrays, params = found
        chosen = from_panel(self, context, ("mode", "make_repaired", "make_piece", "seed"))
        values = {**chosen, **{name: getattr(self, name) for name in
                               ("max_copies", "max_distance", "blend", "segments",
                                "complete_base", "fit_to_surface")}}
        params["repair"] = helpers.repair_parameters(values)
        uid, name, n_vertices = scan_identity(obj)
        start = time.perf_counter()

        def apply(context, meta, arrays):
            return add_repair_outputs(context, uid, name, n_vertices, meta, arrays, chosen,
                                      time.perf_counter() - start)

        return Run("Repair", "repair", arrays, params, apply,
                   "nothing was added")


def add_repair_outputs(context, uid, name, n_vertices, meta, arrays, chosen, seconds):
    """Add the fill (and the repaired object and piece if asked) to the scan `uid`.

    A generator: it yields after each object (the modal run writes one per
    tick) and returns (status, reports).
    """
    obj, problem = gone_problem(uid, name, n_vertices, "repair")
    if problem is not None:
        return {"CANCELLED"}, [("ERROR", problem)]
    if len(arrays["fill_F"]) == 0:
        return {"CANCELLED"}, [("WARNING", f"Nothing is missing from '{obj.name}' around its "
                                           "axis: nothing was added")]
    roles = ["FILL"]
    if chosen["make_repaired"]:
        roles.append("REPAIRED")
    note = ""
    if chosen["make_piece"]:
        if len(arrays.get("piece_F", ())):
            roles.append("PIECE")
        else:
            note = " No printable piece: what is missing is thinner than the voxels."
    added = []
    for role in roles:
        if added:
            yield
            obj, problem = gone_problem(uid, name, n_vertices, "repair")
            if problem is not None:
                return {"CANCELLED"}, [("ERROR", f"{problem} beyond {added[0]!r}")]
        key = role.lower()
        added.append(scan.add_output(
            context, obj, role, arrays[f"{key}_V"], arrays[f"{key}_F"], repair_material(role),
            meta["mode"], (arrays[f"{key}_E"], arrays[f"{key}_CE"])).name)
    if meta["coverage"] is not None:
        before, after = meta["coverage"]
        note = f", coverage {100 * before:.0f} % -> {100 * after:.0f} %" + note
    context.view_layer.update()
    return {"FINISHED"}, [("INFO", f"Repaired '{obj.name}' ({meta['mode']}): fill of "
                                   f"{len(arrays['fill_F'])} triangles{note}; added "
                                   f"{', '.join(repr(n) for n in added)} in {seconds:.1f} s")]


class AXISYM_OT_align_upright(NeedsSupport, WorkerOperator, bpy.types.Operator):
    """Stand the scan upright: its axis on world Z, base down at z = 0 (the drawing position)"""

    bl_idname = "axisym.align_upright"
    bl_label = "Align upright"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (Blender reads a plain set)

    def _gather(self, context):
        found = support_task(self, context, context.active_object.axisym.support_threshold,
                             "align")
        if found is None:
            return None
        obj, arrays, params = found
        uid, name, n_vertices = scan_identity(obj)
        matrix = np.array(obj.matrix_world)

        def apply(context, meta, _arrays):
            target, problem = gone_problem(uid, name, n_vertices, "alignment")
            if problem is not None:
                return {"CANCELLED"}, [("ERROR", problem)]
            if not np.allclose(np.array(target.matrix_world), matrix):
                return {"CANCELLED"}, [("ERROR", f"'{target.name}' was moved during the "
                                                 "alignment: nothing was changed")]
            upright = np.array(meta["upright"])
            target.matrix_world = Matrix((upright @ matrix).tolist())
            context.view_layer.update()
            return {"FINISHED"}, [("INFO", f"'{target.name}' stands upright (the base found "
                                           f"by its {meta['decided_by']})")]

        return Run("Alignment", "orient", arrays, params, apply,
                   "nothing was changed")


class AXISYM_OT_clear(bpy.types.Operator):
    """Remove what AxiSym added to the selected scans: axis Empty, support, stored axis"""

    bl_idname = "axisym.clear"
    bl_label = "Clear AxiSym data"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (Blender reads a plain set)

    with_outputs: BoolProperty(name="Repair outputs too", default=False,
                               description="Also delete the fill, repaired and piece objects")

    @classmethod
    def poll(cls, context):
        problem = None if detect_targets(context) else "Select a mesh object first"
        return _report_problem(cls, problem)

    def execute(self, context):
        removed = []
        for obj in detect_targets(context):
            if obj.mode == "EDIT":
                self.report({"WARNING"}, f"Skipped '{obj.name}': leave Edit Mode first")
                continue
            removed += scan.clear(obj, with_outputs=self.with_outputs)
        self.report({"INFO"}, "Removed " + (", ".join(removed) if removed else "nothing"))
        return {"FINISHED"}


UNIT_ITEMS = [("mm", "Millimetres", ""), ("cm", "Centimetres", ""), ("m", "Metres", ""),
              ("in", "Inches", ""), ("units", "Blender units", "")]


class AXISYM_OT_export_piece(bpy.types.Operator, ExportHelper):
    """Save the missing piece made by Repair as an STL file for 3D printing"""

    bl_idname = "axisym.export_piece"
    bl_label = "Export piece (STL)"
    filename_ext = ".stl"
    filter_glob: StringProperty(default="*.stl", options={"HIDDEN"})

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        problem = scan.scan_problem(obj)
        if problem is None and not scan.outputs(obj, ("PIECE",)):
            problem = f"Repair '{obj.name}' with 'Missing piece' on first"
        return _report_problem(cls, problem)

    def execute(self, context):
        from ..core.meshio import write_mesh

        obj = context.active_object
        piece = scan.outputs(obj, ("PIECE",))[0]
        V, F = scan.own_world_mesh(piece)
        try:
            helpers.write_atomically(self.filepath, lambda tmp: write_mesh(tmp, V, F))
        except (OSError, ValueError) as err:
            self.report({"ERROR"}, f"Could not write {self.filepath}: {err}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Saved '{piece.name}' ({len(F)} triangles) to {self.filepath}")
        return {"FINISHED"}


class AXISYM_OT_export_profile(NeedsSupport, bpy.types.Operator, ExportHelper):
    """Save the scan's profile drawing (section, outline, axis, scale bar) as SVG"""

    bl_idname = "axisym.export_profile"
    bl_label = "Export profile (SVG)"
    filename_ext = ".svg"
    filter_glob: StringProperty(default="*.svg", options={"HIDDEN"})
    units: EnumProperty(name="Scan units", items=UNIT_ITEMS, default="mm",
                        description="What one Blender unit of the scan is (for the scale bar)")
    complete_base: BoolProperty(name="Complete the base", default=False,
                                description="Infer a base lost all round (its height is a "
                                            "guess)")

    def execute(self, context):
        found = support_task(self, context, context.active_object.axisym.support_threshold,
                             "draw the profile of")
        if found is None:
            return {"CANCELLED"}
        obj, arrays, params = found
        params.update(path=self.filepath, units=self.units, title=obj.name,
                      complete_base=self.complete_base, seed=settings(context).seed)
        name = obj.name

        def apply(_context, meta, _arrays):
            return {"FINISHED"}, [("INFO", f"Saved the profile of '{name}' to {meta['path']}")]

        run = Run("Profile", "profile", arrays, params, apply,
                  "no file was written")
        run.compute_here(context.window_manager)
        status, reports = run.finish(context)
        for level, message in reports:
            self.report({level}, message)
        return status


classes = (AXISYM_OT_detect_axis, AXISYM_OT_update_support, AXISYM_OT_paint_support,
           AXISYM_OT_repair, AXISYM_OT_align_upright, AXISYM_OT_clear, AXISYM_OT_export_piece,
           AXISYM_OT_export_profile)
