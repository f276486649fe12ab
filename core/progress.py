"""Progress reporting and cancellation shared by every long computation in core.

A caller (the command line, a Blender worker thread) passes `progress`, a
callable `progress(fraction, message)`. It may raise `Cancelled` to stop the
work between stages; core never catches it.
"""


class Cancelled(Exception):
    """Raised by a progress callback to stop a computation."""


def report(progress, fraction, message):
    """Call `progress(fraction, message)` if a callback was given."""
    if progress is not None:
        progress(float(min(1.0, max(0.0, fraction))), message)


def sub_progress(progress, start, stop):
    """A callback mapping [0, 1] of a sub-task onto [start, stop] of `progress`."""
    if progress is None:
        return None

    def scaled(fraction, message):
        progress(start + (stop - start) * fraction, message)

    return scaled
