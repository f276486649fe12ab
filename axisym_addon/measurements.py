"""Measurements in Blender: the "Measure" operator and the "Measurements" box of the AxiSym panel.

The figures come from `core.measure` on the scan's own mesh in world space
(its object transform applied), about the detected axis, with the support
from the painted support group or the support Detect stored. Lengths are converted with the
scene's unit settings (1 Blender unit = `scale_length` metres): with a unit
system they are stored in metres and volumes in litres; without one
(system None) in Blender units and Blender units cubed. They are written as
custom properties on the scan (`axisym_<figure>` and `axisym_<figure>_pm`,
the unit in `axisym_measure_units`), so they travel with the .blend file
and show in the Object properties; the panel shows them in the scene's units.
The scan's mesh is never changed.
"""

import bpy
import numpy as np
from bpy.props import IntProperty

from . import scan
from .panel import SidebarPanel

SUPPORT_THRESHOLD = 0.5
PREFIX = "axisym_"
# (figure, label) in the order shown; wall thickness statistics share one row.
ROWS = (
    ("height", "Height"),
    ("rim_diameter_outer", "Rim \u2300 outer"),
    ("rim_diameter_inner", "Rim \u2300 inner"),
    ("base_diameter", "Base \u2300"),
    ("max_diameter", "Max \u2300"),
    ("neck_diameter", "Neck \u2300"),
    ("wall_thickness_median", "Wall (median)"),
    ("wall_thickness_at_rim", "Wall at rim"),
    ("capacity", "Capacity"),
    ("material_volume", "Material"),
    ("rim_eve", "Rim EVE"),
    ("base_eve", "Base EVE"),
)
VOLUMES = ("capacity", "material_volume")
SHARES = ("rim_eve", "base_eve")


def scan_world_mesh(obj):
    """World-space vertices (n, 3) and triangles (m, 3) of the object's own mesh."""
    mesh = obj.data
    V = np.empty(3 * len(mesh.vertices))
    mesh.vertices.foreach_get("co", V)
    mesh.calc_loop_triangles()
    F = np.empty(3 * len(mesh.loop_triangles), dtype=np.int64)
    mesh.loop_triangles.foreach_get("vertices", F)
    M = np.array(obj.matrix_world)
    return V.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3], F.reshape(-1, 3)


def support_mask(obj):
    """(n,) bool: the painted or stored support at or above the threshold, or None."""
    weights = scan.support_weights(obj)
    if weights is None:
        return None
    return np.nan_to_num(weights, nan=0.0) >= SUPPORT_THRESHOLD


def scene_units(scene):
    """(metres per Blender unit or None, unit name for core): None without a unit system."""
    settings = scene.unit_settings
    if settings.system == "NONE":
        return None, "BU"
    return float(settings.scale_length), "m"


def write_properties(obj, result):
    """Store a `core.measure.Measurements` as custom properties on `obj`.

    Every figure gets `axisym_<name>` and `axisym_<name>_pm`; a figure that
    could not be measured is removed, with its reason in
    `axisym_<name>_reason`. Also `axisym_measure_units`, `axisym_parts` and
    `axisym_up` (the direction from base to rim, world space).
    """
    from ..core.measure import LENGTH_FIGURES, SHARE_FIGURES, THICKNESS_STATS, VOLUME_FIGURES

    names = [*LENGTH_FIGURES, *(f"wall_thickness_{s}" for s in THICKNESS_STATS),
             *VOLUME_FIGURES, *SHARE_FIGURES]
    for name in names:
        for key in (name, f"{name}_pm", f"{name}_reason"):
            if PREFIX + key in obj:
                del obj[PREFIX + key]
        figure = result.figures.get(name)
        if figure is None:
            obj[f"{PREFIX}{name}_reason"] = result.reasons.get(name, "not measured")
        else:
            obj[PREFIX + name] = float(figure.value)
            obj[f"{PREFIX}{name}_pm"] = float(figure.plusminus)
    obj[PREFIX + "measure_units"] = result.units
    obj[PREFIX + "parts"] = ", ".join(result.parts)
    obj[PREFIX + "up"] = [float(x) for x in result.orientation.up]


def format_figure(scene, obj, name):
    """'value +/- e unit' of a stored figure in the scene's units, or None."""
    if PREFIX + name not in obj:
        return None
    value, pm = obj[PREFIX + name], obj[f"{PREFIX}{name}_pm"]
    if name in SHARES:
        return f"{value:.2f} \u00b1 {pm:.2f}"
    units = obj.get(PREFIX + "measure_units", "BU")
    if name in VOLUMES:
        unit = "l" if units == "m" else f"{units}\u00b3"
        return f"{value:.4g} \u00b1 {pm:.2g} {unit}"
    if units == "m":
        system = scene.unit_settings.system

        def show(x):
            return bpy.utils.units.to_string(system, "LENGTH", x, precision=4)

        return f"{show(value)} \u00b1 {show(pm)}"
    return f"{value:.4g} \u00b1 {pm:.2g} {units}"


class AXISYM_OT_measure(bpy.types.Operator):
    """Measure the scan about its axis: diameters, height, wall, capacity, EVE, with +/-"""

    bl_idname = "axisym.measure"
    bl_label = "Measure"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (Blender reads a plain set)

    refits: IntProperty(name="Refits", default=8, min=0, max=64,
                        description="Axis refits on resampled support behind each +/-")
    seed: IntProperty(name="Seed", default=0, min=0)

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH"

    def execute(self, context):
        from ..core.axis import Axis
        from ..core.measure import measure

        obj = context.active_object
        found = scan.world_axis(obj)
        if found is None:
            self.report({"ERROR"}, f"Detect the axis of '{obj.name}' first")
            return {"CANCELLED"}
        V, F = scan_world_mesh(obj)
        metres, units = scene_units(context.scene)
        scale = 1.0 if metres is None else metres
        direction, point = found
        try:
            axis = Axis(direction, np.asarray(point) * scale)
            result = measure(V * scale, F, axis, support_mask(obj), units=units,
                             refits=self.refits, rng=self.seed)
        except ValueError as err:
            self.report({"ERROR"}, f"Cannot measure '{obj.name}': {err}")
            return {"CANCELLED"}
        write_properties(obj, result)
        self.report({"INFO"}, f"Measured '{obj.name}': parts {', '.join(result.parts)}")
        return {"FINISHED"}


class AXISYM_PT_measurements(SidebarPanel, bpy.types.Panel):
    bl_label = "Measurements"
    bl_parent_id = "AXISYM_PT_axis"

    def draw(self, context):
        layout = self.layout
        layout.operator(AXISYM_OT_measure.bl_idname, icon="DRIVER_DISTANCE")
        obj = context.active_object
        if obj is None or PREFIX + "parts" not in obj:
            layout.label(text="Detect the axis, then measure")
            return
        box = layout.box()
        box.label(text=f"Parts: {obj[PREFIX + 'parts'] or 'none'}")
        for name, label in ROWS:
            text = format_figure(context.scene, obj, name)
            if text is not None:
                row = box.row()
                row.label(text=label)
                row.label(text=text)


classes = (AXISYM_OT_measure, AXISYM_PT_measurements)
