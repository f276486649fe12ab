"""The "AxiSym" tab in the 3D Viewport's sidebar: settings, actions, the active scan's axis."""

import bpy

from . import scan


class SidebarPanel:
    """Where AxiSym's panels are: the "AxiSym" tab of the 3D Viewport's sidebar (a mixin).

    A panel's id is its class name (Blender's default when `bl_idname` is unset).
    """

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "AxiSym"


class AXISYM_PT_axis(SidebarPanel, bpy.types.Panel):
    bl_label = "Axis of revolution"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.axisym
        col = layout.column(align=True)
        col.prop(settings, "method")
        col.prop(settings, "descriptor")
        col.prop(settings, "seed")
        col = layout.column(align=True)
        col.operator("axisym.detect_axis", icon="EMPTY_SINGLE_ARROW")
        col.operator("axisym.update_support", icon="FILE_REFRESH")
        col.operator("axisym.paint_support", icon="BRUSH_DATA")
        layout.prop(settings, "show_support")
        layout.operator("axisym.align_upright", icon="EMPTY_ARROWS")

        obj = context.active_object
        # Any object carries AxiSym's properties; only a mesh is a scan.
        if obj is None or obj.type != "MESH" or not obj.axisym.has_axis:
            layout.label(text="Select pot scans and detect their axis")
            return
        box = layout.box()
        link = obj.axisym
        if scan.axis_is_stale(obj):
            box.label(text=f"Confidence: {link.confidence:.2f} (axis moved: recompute)",
                      icon="ERROR")
        else:
            box.label(text=f"Confidence: {link.confidence:.2f}")
        empty = scan.axis_empty(obj)
        box.label(text=f"Axis: {empty.name if empty else 'stored (no Empty)'}",
                  icon="EMPTY_SINGLE_ARROW")
        if scan.SUPPORT_GROUP in obj.vertex_groups:
            box.label(text=f"Support: painted in '{scan.SUPPORT_GROUP}'", icon="GROUP_VERTEX")
        elif scan.has_support(obj):
            box.label(text="Support: stored (Paint support to edit it)", icon="GROUP_VERTEX")
        layout.operator("axisym.clear", icon="TRASH")


class AXISYM_PT_repair(SidebarPanel, bpy.types.Panel):
    bl_label = "Repair"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.axisym
        layout.prop(settings, "mode", expand=True)
        col = layout.column(align=True)
        col.prop(settings, "make_repaired")
        col.prop(settings, "make_piece")
        layout.operator("axisym.repair", icon="MOD_BUILD")
        col = layout.column(align=True)
        col.operator("axisym.export_piece", icon="EXPORT")
        col.operator("axisym.export_profile", icon="EXPORT")


classes = (AXISYM_PT_axis, AXISYM_PT_repair)
