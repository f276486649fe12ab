"""The computations the Blender layer asks of core, with plain inputs and outputs.

Each task takes `arrays` (a dict of numpy arrays), `params` (JSON-able
values) and a `progress(fraction, message)` callback, and returns
`(meta, arrays)`: JSON-able values and a dict of numpy arrays. Nothing here
imports bpy, so the same function runs inside Blender (scripts, background
mode) and in the worker process (`axisym_addon.worker`) that keeps the
interface responsive; core is imported on first use only.

Geometry arrives in object space with the object's 4x4 world matrix
(`<name>_matrix`), so that Blender's main thread only copies it out; the
tasks work in world space.
"""

from __future__ import annotations

import numpy as np

from . import helpers


def _axis(params):
    from ..core.axis import Axis

    return Axis(params["axis_direction"], params["axis_point"])


def world(arrays, name):
    """`arrays[name]` (n, 3) in world space: mapped by `arrays[name + "_matrix"]` if given."""
    matrix = arrays.get(f"{name}_matrix")
    V = np.asarray(arrays[name], dtype=float)
    return V if matrix is None else helpers.to_world(V, matrix)


def _labelled(progress, prefix):
    if progress is None or not prefix:
        return progress
    return lambda fraction, message: progress(fraction, prefix + message)


def detect(arrays, params, progress=None):
    """Detect the axis of each scan `i` in `arrays` (`V{i}`, `F{i}`; `Vown{i}`, `Fown{i}`).

    `V{i}` (n, 3), `F{i}` (m, 3) are the evaluated mesh; `Vown{i}`, `Fown{i}`
    the object's own mesh when the modifiers change the vertex count (the
    support is stored on the object's own vertices, so it is measured there).
    `params`: `count` (scans) and `detect` (keyword arguments of
    `core.detect.detect_axis`).

    Returns
    -------
    meta : dict
        `scans`: per scan `error` (bad input) or `found`, `reason`,
        `direction`, `point`, `confidence`, `threshold`, `seconds` and
        `note`.
    arrays : dict
        `support{i}` (n_own,) float for each scan with an axis.
    """
    import time

    from ..core.detect import detect_axis, support_options
    from ..core.progress import sub_progress
    from ..core.support import symmetric_support

    count = int(params["count"])
    scans, out = [], {}
    for i in range(count):
        prefix = f"{params['names'][i]} ({i + 1}/{count}): " if count > 1 else ""
        part = _labelled(sub_progress(progress, i / count, (i + 1) / count), prefix)
        start = time.perf_counter()
        try:
            result = detect_axis(world(arrays, f"V{i}"), arrays[f"F{i}"], progress=part,
                                 **params["detect"])
        except ValueError as err:
            scans.append({"error": str(err)})
            continue
        entry = {"found": result.axis is not None, "reason": result.reason,
                 "confidence": float(result.confidence),
                 "threshold": float(result.support_threshold), "note": ""}
        if result.axis is not None:
            entry["direction"] = result.axis.direction.tolist()
            entry["point"] = result.axis.point.tolist()
            values = result.support
            if f"Vown{i}" in arrays:
                own_F = arrays[f"Fown{i}"]
                entry["note"] = "modifiers change the vertex count: support measured without them"
                try:
                    values = symmetric_support(
                        world(arrays, f"Vown{i}"), result.axis, F=own_F if len(own_F) else None,
                        **support_options(result.parameters)).values
                except ValueError as err:
                    values = None
                    entry["note"] = f"no support stored ({err})"
            if values is not None:
                out[f"support{i}"] = np.asarray(values, dtype=np.float32)
        entry["seconds"] = time.perf_counter() - start
        scans.append(entry)
    return {"scans": scans}, out


def support(arrays, params, progress=None):
    """Support and confidence of the axis in `params` on the mesh `V` (n, 3), `F` (m, 3).

    `params`: `axis_direction`, `axis_point`, `support_lambda`, `support_measure`,
    `support_threshold` (the detection parameters' names).

    Returns
    -------
    meta : dict
        `threshold`, `share` (of vertices in the support) and `confidence`
        (None when the mesh has no faces to measure it on).
    arrays : dict
        `support` (n,) float.
    """
    from ..core.detect import AxisDetector, support_options
    from ..core.progress import report
    from ..core.support import symmetric_support

    axis = _axis(params)
    options = support_options(params)
    V, F = world(arrays, "V"), arrays["F"]
    report(progress, 0.0, "measuring the support")
    result = symmetric_support(V, axis, F=F if len(F) else None, **options)
    confidence = None
    if len(F):
        report(progress, 0.6, "measuring the confidence")
        confidence = AxisDetector(V, F).confidence(axis, lam=options["lam"],
                                                   measure=options["measure"])
    report(progress, 1.0, "support done")
    meta = {"threshold": float(result.threshold), "share": float(np.mean(result.mask)),
            "confidence": confidence}
    return meta, {"support": np.asarray(result.values, dtype=np.float32)}


def repair(arrays, params, progress=None):
    """Repair the mesh `V` (n, 3), `F` (m, 3) about the axis from the support `mask` (n,).

    `params`: `axis_direction`, `axis_point` and `repair` (keyword arguments
    of `core.repair.repair`).

    Returns
    -------
    meta : dict
        `mode`, `coverage` (before, after) or None, `notes`.
    arrays : dict
        `<role>_V` (in the object space of `V_matrix`), `<role>_F`, and the
        edges `<role>_E`, `<role>_CE` (see `helpers.mesh_edges`) for the
        roles fill, repaired and, if asked for, piece.
    """
    from ..core.repair import repair as core_repair

    result = core_repair(world(arrays, "V"), arrays["F"], _axis(params),
                         arrays["mask"].astype(bool),
                         progress=progress, **params["repair"])
    # Stitched (a closed scan by exact union, an open one bridged along the break), else
    # (a non-manifold scan) the scan with its fill.
    meshes = {"fill": result.fill, "repaired": result.stitched or result.repaired}
    if result.piece is not None:
        meshes["piece"] = result.piece
    out = {}
    matrix = arrays.get("V_matrix", np.eye(4))
    for role, (V, F) in meshes.items():
        # In the scan's coordinates (the outputs are parented to it), in Blender's
        # types, with the edges: Blender builds each mesh with bulk copies only.
        out[f"{role}_V"] = helpers.to_local(V, matrix).astype(np.float32)
        out[f"{role}_F"] = np.asarray(F, dtype=np.int32)
        out[f"{role}_E"], out[f"{role}_CE"] = helpers.mesh_edges(F)
    meta = {"mode": result.mode, "notes": list(result.notes),
            "coverage": None if result.coverage is None else [float(c) for c in result.coverage]}
    return meta, out


def profile(arrays, params, progress=None):
    """Extract the profile of `V`, `F` on the support `mask` and write it as SVG.

    `params`: `axis_direction`, `axis_point`, `path`, `units`, `title`,
    `complete_base`, `seed`. The file is written whole or not at all.

    Returns
    -------
    meta : dict
        `path` and `wall_thickness`.
    arrays : dict
        Empty.
    """
    from ..core.profile import extract_profile
    from ..core.profile_svg import profile_svg
    from ..core.progress import report

    report(progress, 0.0, "extracting the profile")
    found = extract_profile(world(arrays, "V"), arrays["F"], _axis(params),
                            arrays["mask"].astype(bool), rng=params["seed"],
                            complete_base=params["complete_base"])
    report(progress, 0.9, "writing the drawing")
    text = profile_svg(found, units=params["units"], title=params["title"])
    helpers.write_atomically(params["path"], lambda tmp: _write_text(tmp, text))
    return {"path": params["path"], "wall_thickness": float(found.wall_thickness)}, {}


def orient(arrays, params, progress=None):
    """The upright transform of `V` (n, 3), `F` (m, 3) about the axis (support `mask`).

    Returns
    -------
    meta : dict
        `upright` (4, 4) as nested lists (world to upright world), `up` (3,)
        and `decided_by` (see `core.orientation.Orientation`).
    arrays : dict
        Empty.
    """
    from ..core.orientation import orient as core_orient
    from ..core.progress import report

    report(progress, 0.0, "finding the base")
    found = core_orient(world(arrays, "V"), arrays["F"], _axis(params), arrays["mask"].astype(bool))
    return found.to_json(), {}


def _write_text(path, text):
    with open(path, "w", encoding="utf-8") as out:
        out.write(text)


TASKS = {"detect": detect, "support": support, "repair": repair, "profile": profile,
         "orient": orient}


def run_task(name, arrays, params, progress=None):
    """Run the task `name` of `TASKS`: (meta, arrays)."""
    return TASKS[name](arrays, params, progress)
