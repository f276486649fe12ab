"""The Blender layer of AxiSym: operators and panels that call `core`."""


def register():
    pass


def unregister():
    pass
