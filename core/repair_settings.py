"""The tuning options of each repair mode, as frozen dataclasses.

`core.repair.repair(..., mode=mode, **options)` and the mode functions take
their options by these field names (the command line's JSON output, the
add-on and the batch runner use the same names); `core.repair.mode_defaults`
lists them. Lengths are fractions of the mesh's bounding-box diagonal.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import ClassVar

import numpy as np

from .nicp import DEFAULT_STIFFNESS

# The blend's correspondence tests (degrees, and a multiple of the median distance),
# compared in benchmarks/blend_creases.py.
BLEND_NORMAL_ANGLE = 60.0
BLEND_CREASE_ANGLE = 60.0
BLEND_OUTLIER_FACTOR = 5.0


def _check_angles(settings):
    if not np.isfinite(settings.normal_angle) or not 0 < settings.normal_angle <= 180:
        raise ValueError(f"normal_angle must lie in (0, 180] degrees; got {settings.normal_angle}")
    crease = settings.crease_angle
    if crease is not None and (not np.isfinite(crease) or not 0 < crease <= 180):
        raise ValueError(f"crease_angle must lie in (0, 180] degrees or be None; got {crease}")
    factor = settings.outlier_factor
    if factor is not None and (not np.isfinite(factor) or factor <= 0):
        raise ValueError(f"outlier_factor must be a positive number or None; got {factor}")


def _check_non_negative(settings, names):
    for name in names:
        value = getattr(settings, name)
        if not np.isfinite(value) or value < 0:
            raise ValueError(f"{name} must be a non-negative number; got {value}")


@dataclass(frozen=True)
class RotateSettings:
    """Rotated copies of the support blended by non-rigid ICP (`core.repair_rotate`).

    Attributes
    ----------
    max_copies : int
        Most copies to place.
    min_gain : float
        Stop once the best rotation would cover less than this share of the
        cells.
    overlap : float
        Degrees by which a copy reaches over the existing surface on each
        side, giving the non-rigid blend correspondences.
    max_distance : float
        Non-rigid ICP ignores correspondences farther than this fraction of
        the object's diagonal (1 % in the paper).
    trim_distance : float
        Copy faces closer than this fraction of the diagonal to the interior
        of existing surface, facing the same way, are removed.
    stiffness : sequence of float
        Stiffness schedule of the non-rigid ICP (see `core.nicp`).
    blend : bool
        Blend each copy by non-rigid ICP; False places rigid copies.
    normal_angle : float
        The blend drops correspondences whose source and target normals
        differ by more than this many degrees.
    crease_angle : float or None
        The blend drops correspondences on target edges creased by more than
        this many degrees: on a closed scan of a broken pot the wall turns
        there onto a break face, which pulled copies off the wall. None: on
        the target's boundary only, as before (`benchmarks/blend_creases.py`
        compares them).
    outlier_factor : float or None
        The blend drops correspondences farther than this many times the
        median distance of the copy's first matches (those within a tenth of
        an edge are kept): a copy that already lies on the wall is not pulled
        onto a break edge that wear has rounded off, where no crease tells
        it. None: no such test, as in the paper.
    """

    mode: ClassVar[str] = "rotate"
    max_copies: int = 12
    min_gain: float = 0.005
    overlap: float = 10.0
    max_distance: float = 0.01
    trim_distance: float = 0.01
    stiffness: tuple = DEFAULT_STIFFNESS
    blend: bool = True
    normal_angle: float = BLEND_NORMAL_ANGLE
    crease_angle: float | None = BLEND_CREASE_ANGLE
    outlier_factor: float | None = BLEND_OUTLIER_FACTOR

    def __post_init__(self):
        if int(self.max_copies) < 0:
            raise ValueError("max_copies must be >= 0")
        _check_non_negative(self, ("overlap", "max_distance", "trim_distance", "min_gain"))
        _check_angles(self)


@dataclass(frozen=True)
class RevolveSettings:
    """The profile revolved into a complete idealised vessel (`core.repair_revolve`).

    Attributes
    ----------
    segments : int or None
        Angular resolution (see `core.repair_revolve.revolve_profile`); None
        chooses it from the mesh's edge length.
    fill_tolerance : float
        Faces of the solid farther than this fraction of the diagonal from
        the input form the fill.
    complete_base : bool
        Infer a base lost all round by continuing the lowest wall down its
        own curve (see `core.profile.extract_profile`).
    fit_to_surface : bool
        Move the fill along its normals to meet the surface beside it, where
        the vessel is not quite round (`core.seam_fit`); False keeps the
        idealised profile's surface.
    """

    mode: ClassVar[str] = "revolve"
    segments: int | None = None
    fill_tolerance: float = 0.01
    complete_base: bool = False
    fit_to_surface: bool = True

    def __post_init__(self):
        _check_non_negative(self, ("fill_tolerance",))


@dataclass(frozen=True)
class AutoSettings:
    """Rotated copies where the support shows a height, the profile elsewhere (`core.repair_auto`).

    Attributes
    ----------
    max_copies : int
        Most rotated copies (see `RotateSettings`).
    stiffness : sequence of float
        Non-rigid ICP stiffness schedule for the copies.
    blend : bool
        Blend the copies by non-rigid ICP (False: rigid copies).
    normal_angle, crease_angle, outlier_factor : float, float or None, float or None
        The blend's correspondence tests (see `RotateSettings`).
    complete_base : bool
        Infer a base lost all round, with nothing below the break to show
        where it was: the lowest wall is continued down its own curve (at
        most `core.profile.BASE_DEPTH` of the surviving height, never past
        where it would meet the axis) and closed by a floor of the wall's
        thickness (see `core.profile.extrapolate_base`). Off by default: that
        height is a guess, and a guess too low or too high scores below the
        input (`benchmarks/base_inference.py`, on generated pots and real
        scans). A foot sherd below the break is always joined.
    segments : int or None
        Angular resolution of the revolved profile.
    fill_tolerance : float
        Profile triangles farther than this fraction of the diagonal from
        the original and the copies form the profile's fill.
    fit_to_surface : bool
        Move the profile's fill along its normals to meet the surface and
        the copies beside it (see `RevolveSettings`).
    """

    mode: ClassVar[str] = "auto"
    max_copies: int = 12
    stiffness: tuple = DEFAULT_STIFFNESS
    blend: bool = True
    normal_angle: float = BLEND_NORMAL_ANGLE
    crease_angle: float | None = BLEND_CREASE_ANGLE
    outlier_factor: float | None = BLEND_OUTLIER_FACTOR
    complete_base: bool = False
    segments: int | None = None
    fill_tolerance: float = 0.01
    fit_to_surface: bool = True

    def __post_init__(self):
        if int(self.max_copies) < 0:
            raise ValueError("max_copies must be >= 0")
        _check_non_negative(self, ("fill_tolerance",))
        _check_angles(self)

    def rotate(self):
        """The settings of the rotate stage."""
        return RotateSettings(max_copies=self.max_copies, stiffness=self.stiffness,
                              blend=self.blend, normal_angle=self.normal_angle,
                              crease_angle=self.crease_angle,
                              outlier_factor=self.outlier_factor)


SETTINGS = {cls.mode: cls for cls in (AutoSettings, RotateSettings, RevolveSettings)}


def option_names(settings_class):
    """The option (field) names of a settings class, in their order."""
    return tuple(f.name for f in fields(settings_class))


def resolve_settings(settings_class, settings=None, **options):
    """`settings` (default: the class's defaults) with the named `options` replaced.

    Raises
    ------
    ValueError
        An option the mode does not have (the message lists those it has),
        or a value out of range.
    """
    allowed = option_names(settings_class)
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise ValueError(f"unknown option(s) for {settings_class.mode} mode: "
                         f"{', '.join(unknown)} (accepted: {', '.join(allowed)})")
    if settings is None:
        return settings_class(**options)
    if not isinstance(settings, settings_class):
        raise ValueError(f"settings for {settings_class.mode} mode must be a "
                         f"{settings_class.__name__}; got {type(settings).__name__}")
    return replace(settings, **options)
