"""AxiSym core: partial axial symmetry of triangle meshes (numpy, scipy, libigl only).

Nothing here imports bpy or mathutils: the same code runs in Blender, on the
command line (`python -m core`) and in tests.
"""
