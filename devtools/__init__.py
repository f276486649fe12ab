"""Development-only tools: the generator of test and benchmark pots.

Never shipped in the Blender extension and never imported by `core/`.
"""
