"""AxiSym: find the axis of revolution of damaged pottery scans and repair them.

This file is the Blender extension's entry point. It only hands over to
`axisym_addon`; outside Blender (tests, the command line) it does nothing, so
that `core` imports without bpy.
"""

try:
    import bpy
except ImportError:  # plain Python: core and tests only
    bpy = None

if bpy is not None:
    from .axisym_addon import register, unregister  # noqa: F401
