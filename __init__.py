"""AxiSym: find the axis of revolution of damaged pottery scans and repair them.

This file is the Blender extension's entry point. It imports nothing at
import time, so that tools which import the repository root as a package
(pytest does) need neither bpy nor a package name; Blender calls
`register` and `unregister`, which hand over to `axisym_addon`.
"""


def register():
    from .axisym_addon import register as register_addon

    register_addon()


def unregister():
    from .axisym_addon import unregister as unregister_addon

    unregister_addon()
