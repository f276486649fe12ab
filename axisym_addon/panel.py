"""The "AxiSym" tab in the 3D Viewport's sidebar."""

import bpy

from .operators import SUPPORT_COLORS, SUPPORT_GROUP, axis_empty_name


class AXISYM_PT_axis(bpy.types.Panel):
    bl_label = "Axis of revolution"
    bl_idname = "AXISYM_PT_axis"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "AxiSym"

    def draw(self, context):
        layout = self.layout
        col = layout.column(align=True)
        col.operator("axisym.detect_axis", icon="EMPTY_SINGLE_ARROW")
        col.operator("axisym.update_support", icon="FILE_REFRESH")
        col.operator("axisym.paint_support", icon="BRUSH_DATA")

        obj = context.active_object
        if obj is None or "axisym_confidence" not in obj:
            layout.label(text="Select a pot scan and detect its axis")
            return
        box = layout.box()
        box.label(text=f"Confidence: {obj['axisym_confidence']:.2f}")
        d = obj.get("axisym_direction")
        if d is not None:
            box.label(text="Direction: " + ", ".join(f"{x:.3f}" for x in d))
        box.label(text=f"Axis: {axis_empty_name(obj)}", icon="EMPTY_SINGLE_ARROW")
        if SUPPORT_GROUP in obj.vertex_groups:
            box.label(text=f"Support weights: '{SUPPORT_GROUP}'", icon="GROUP_VERTEX")
        if SUPPORT_COLORS in obj.data.attributes:
            box.label(text=f"Support colours: '{SUPPORT_COLORS}'", icon="GROUP_VCOL")


classes = (AXISYM_PT_axis,)
