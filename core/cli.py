"""Command line: `python -m core detect MESH ...` and `python -m core repair MESH ...`.

A stable contract for batch runs (`core.command`): exit status 0 when the
analysis ran (an axis found, or reliably not found: then `repair` writes no
file and says so on stderr); 2 with one line on stderr for bad input or
arguments; 3 when the analysis failed on a valid input; 130 when interrupted.
Every output path is checked before any work, and all outputs of a run are
written atomically together (`core.outputs`): a failed or interrupted run
leaves no file behind and never replaces the input.

A new subcommand plugs in with one line in `build_parser`: its module's
``add_parser(commands)`` adds a parser with ``set_defaults(run=...)``; `main`
runs it under the same contract.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import numbers
import sys
from pathlib import Path

import numpy as np

from . import measure_cli
from .batch import add_parser as add_batch_parser
from .command import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    BadInput,
    add_common_options,
    run_command,
    warning_notes,
)
from .meshio import WRITABLE, read_mesh
from .outputs import Output, OutputSet, check_outputs, json_text
from .repair import MODES


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        # One line, as for every other bad input; --help shows the usage.
        print(f"{self.prog}: error: {message} (see --help)", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


MESH_HELP = "PLY, OBJ, OFF, STL, glTF or GLB file"
OVERWRITE_HELP = ("allow an output to replace the input file (otherwise refused: the scan "
                  "is never overwritten by accident)")


def build_parser():
    parser = _Parser(prog="python -m core",
                     description="Axis of revolution of damaged pottery scans. Exit status: "
                                 "0 it ran, 2 bad input or arguments, 3 the analysis failed, "
                                 "130 interrupted.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    detect = commands.add_parser("detect", help="find the generator axis and the symmetric support")
    detect.add_argument("mesh", type=Path, help=MESH_HELP)
    detect.add_argument("--json", type=Path, help="write the result here (default: stdout)")
    detect.add_argument("--support-npy", type=Path, help="write the per-vertex support (.npy)")
    detect.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    detect.add_argument("--paper", action="store_true",
                        help="the paper's pipeline and parameters (IKS on the full mesh; slower)")
    detect.add_argument("--descriptor", help="surface function: hks, wks, iks or curvature")
    detect.add_argument("--force-overwrite-input", action="store_true", help=OVERWRITE_HELP)
    add_common_options(detect)
    detect.set_defaults(run=run_detect)

    repair = commands.add_parser(
        "repair", help="complete the missing part: fill, repaired mesh, printable piece, profile",
        description="Complete a damaged vessel around its axis. The axis comes from --axis-json "
                    "(as written by 'detect'; its support is recomputed for that axis unless "
                    "--support-npy gives one) or, without it, from a detection run first. "
                    "Exit status: 0 it ran (with no axis found, nothing is repaired and no "
                    "file written), 2 bad input (one line on stderr), 3 the analysis failed, "
                    "130 interrupted. All outputs are written together at the end, or none.")
    repair.add_argument("mesh", type=Path, help=MESH_HELP)
    repair.add_argument("--out", type=Path, required=True,
                        help="the repaired mesh (original with fill, or revolved solid beside "
                             "the original: its inside is well defined)")
    repair.add_argument("--fill-out", type=Path,
                        help="the new geometry alone (not written when nothing is missing)")
    repair.add_argument("--piece-out", type=Path,
                        help="the missing piece as a watertight solid, for 3D printing")
    repair.add_argument("--profile-svg", type=Path,
                        help="the profile drawn in the archaeological convention (SVG)")
    repair.add_argument("--axis-json", type=Path,
                        help="axis from 'detect --json' (or a {direction, point} object)")
    repair.add_argument("--support-npy", type=Path,
                        help="per-vertex support in [0, 1] (from 'detect --support-npy'), used "
                             "with --axis-json instead of recomputing it")
    repair.add_argument("--mode", choices=MODES, default="auto",
                        help="auto: rotated copies where the support shows a height, the "
                             "profile where the damage runs all round; rotate: rotated copies "
                             "only (the paper); revolve: the revolved profile only")
    repair.add_argument("--stitch", choices=("auto", "always", "never"), default="auto",
                        help="--out as one stitched mesh: auto where the input is "
                             "edge-manifold (a closed input by exact union, an open one by "
                             "bridging the fill's border to the break's), always also for a "
                             "non-manifold input (voxels)")
    repair.add_argument("--json", type=Path,
                        help="write a report here: axis used, mesh sizes, coverage, timings")
    repair.add_argument("--units", default="mm", help="length unit named on the SVG scale bar")
    repair.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    repair.add_argument("--force-overwrite-input", action="store_true", help=OVERWRITE_HELP)
    add_common_options(repair)
    repair.set_defaults(run=run_repair)
    measure_cli.add_parser(commands)
    add_batch_parser(commands)
    return parser


def _progress(quiet):
    if quiet:
        return None
    last = [-1]

    def show(fraction, message):
        percent = int(100 * fraction)
        if percent // 10 != last[0] // 10:
            print(f"[{percent:3d} %] {message}", file=sys.stderr, flush=True)
            last[0] = percent

    return show


def _read_input_mesh(path):
    """(V, F, notes) of the input mesh; notes say what the reader changed."""
    notes = []
    V, F = read_mesh(path, notes)
    return V, F, notes


@contextlib.contextmanager
def _about(path):
    """Name the input file in a bad-input message raised by the analysis (the validator's)."""
    try:
        yield
    except BadInput:
        raise
    except ValueError as err:
        raise BadInput(f"{path.name}: {err}") from err


def _with_notes(doc, *notes):
    """`doc` with its "notes" extended by the reader's notes and the library warnings."""
    merged = list(doc.get("notes") or [])
    for group in (*notes, warning_notes()):
        merged.extend(note for note in group if note not in merged)
    return {**doc, "notes": merged}


def run_detect(args):
    from .detect import detect_axis

    check_outputs([Output("--json", args.json, (".json",)),
                   Output("--support-npy", args.support_npy, (".npy",))],
                  inputs=[("mesh", args.mesh)], overwrite_input=args.force_overwrite_input)
    V, F, notes = _read_input_mesh(args.mesh)
    with _about(args.mesh):
        result = detect_axis(V, F, method="paper" if args.paper else "default",
                             descriptor=args.descriptor, rng=args.seed,
                             progress=_progress(args.quiet))
    doc = _with_notes(result.to_json(), notes)
    with OutputSet() as out:
        if args.json is not None:
            out.json(args.json, doc)
        if args.support_npy is not None:
            out.npy(args.support_npy, result.support.astype(np.float64))
    if args.json is None:
        print(json_text(doc), end="")
    if not args.quiet:
        if result.axis is None:
            print(f"no axis: {result.reason}", file=sys.stderr)
        else:
            d, p = result.axis.direction, result.axis.point
            print(f"axis direction {np.round(d, 4).tolist()} through {np.round(p, 4).tolist()}, "
                  f"confidence {result.confidence:.2f}", file=sys.stderr)
    return EXIT_OK


def _real_number(value):
    """True for an int or float that is finite (booleans are not numbers here)."""
    return (isinstance(value, numbers.Real) and not isinstance(value, bool)
            and math.isfinite(value))


def _vector3(value, name, where):
    if (not isinstance(value, list) or len(value) != 3
            or not all(_real_number(x) for x in value)):
        raise BadInput(f"{where}: the axis {name} must be a list of three finite numbers; "
                       f"got {json.dumps(value)[:60]}")
    return np.array(value, dtype=float)


def _axis_from_json(path):
    """(axis or None, reason, support parameters) from a 'detect' JSON document.

    Strict: the direction and point are lists of three finite real numbers
    (not booleans), the direction is not zero, and the support parameters,
    when present, have their documented types and ranges.
    """
    from .axis import Axis
    from .detect import support_options

    where = f"--axis-json {path.name}"
    if path.suffix.lower() != ".json":
        raise BadInput(f"{where}: expected a .json file")
    if not path.is_file():
        raise BadInput(f"--axis-json {path}: no such file")
    try:
        doc = json.loads(path.read_bytes().decode("utf-8"),
                         parse_constant=lambda name: float("nan"))
    except UnicodeDecodeError:
        raise BadInput(f"{where}: not a text file") from None
    except json.JSONDecodeError as err:
        raise BadInput(f"{where}: not valid JSON ({err.msg}, line {err.lineno})") from None
    except RecursionError:
        raise BadInput(f"{where}: nested too deeply to be an axis document") from None
    if not isinstance(doc, dict):
        raise BadInput(f"{where}: expected a JSON object with an 'axis'")
    if "axis" not in doc and "direction" in doc:
        doc = {"axis": doc}
    if "axis" not in doc:
        raise BadInput(f"{where}: no 'axis' in the document")
    if doc["axis"] is None:
        reason = doc.get("reason")
        if not isinstance(reason, str) or not reason:
            reason = "the detection found none"
        return None, reason, {}
    axis_doc = doc["axis"]
    if not isinstance(axis_doc, dict) or not {"direction", "point"} <= set(axis_doc):
        raise BadInput(f"{where}: 'axis' must be an object with 'direction' and 'point'")
    direction = _vector3(axis_doc["direction"], "direction", where)
    point = _vector3(axis_doc["point"], "point", where)
    if not np.linalg.norm(direction) > 0:
        raise BadInput(f"{where}: the axis direction is zero")
    params = doc.get("parameters")
    if params is None:
        params = {}
    if not isinstance(params, dict):
        raise BadInput(f"{where}: 'parameters' must be an object")
    lam = params.get("support_lambda", 0.01)
    measure = params.get("support_measure", "coverage")
    threshold = params.get("support_threshold", 0.5)
    if not _real_number(lam) or not 0 < lam < 1:
        raise BadInput(f"{where}: support_lambda must be a number in (0, 1)")
    if measure not in ("coverage", "count"):
        raise BadInput(f"{where}: support_measure must be 'coverage' or 'count'")
    if not _real_number(threshold) or not 0 <= threshold <= 1:
        raise BadInput(f"{where}: support_threshold must be a number in [0, 1]")
    support = support_options({"support_lambda": lam, "support_measure": measure,
                               "support_threshold": threshold})
    return Axis(direction, point), None, support


def _load_support(path, n_vertices):
    """Per-vertex support values (n,) float in [0, 1] from a ``.npy`` file, strictly checked."""
    where = f"--support-npy {path.name}"
    if path.suffix.lower() == ".npz":
        raise BadInput(f"{where}: an .npz archive; give the .npy array that "
                       "'detect --support-npy' writes")
    if path.suffix.lower() != ".npy":
        raise BadInput(f"{where}: expected a .npy file")
    if not path.is_file():
        raise BadInput(f"--support-npy {path}: no such file")
    try:
        values = np.load(path, allow_pickle=False)
    except (ValueError, EOFError, OSError) as err:
        raise BadInput(f"{where}: not a readable .npy array ({' '.join(str(err).split())[:80]})"
                       ) from None
    if not isinstance(values, np.ndarray):
        raise BadInput(f"{where}: not a single array")
    if values.dtype.kind not in "biuf":
        raise BadInput(f"{where}: values of type {values.dtype} (real numbers in [0, 1] needed)")
    if values.shape != (n_vertices,):
        raise BadInput(f"{where}: {values.shape} values for {n_vertices} vertices "
                       f"(one value per vertex needed)")
    values = values.astype(float)
    if not np.isfinite(values).all():
        raise BadInput(f"{where}: {int((~np.isfinite(values)).sum())} values are NaN or infinite")
    if values.min() < 0 or values.max() > 1:
        raise BadInput(f"{where}: values outside [0, 1] (from {values.min():.4g} "
                       f"to {values.max():.4g})")
    return values


def run_repair(args):
    from .repair import repair

    if args.support_npy is not None and args.axis_json is None:
        raise BadInput("--support-npy needs --axis-json (the support belongs to an axis)")
    check_outputs([Output("--out", args.out, WRITABLE),
                   Output("--fill-out", args.fill_out, WRITABLE),
                   Output("--piece-out", args.piece_out, WRITABLE),
                   Output("--profile-svg", args.profile_svg, (".svg",)),
                   Output("--json", args.json, (".json",))],
                  inputs=[("mesh", args.mesh), ("--axis-json", args.axis_json),
                          ("--support-npy", args.support_npy)],
                  overwrite_input=args.force_overwrite_input)
    V, F, notes = _read_input_mesh(args.mesh)
    axis, reason, mask, progress = _axis_and_support(args, V, F, _progress(args.quiet))
    if axis is None:
        print(f"no axis: {reason}; nothing repaired, no file written", file=sys.stderr)
        return EXIT_OK

    with _about(args.mesh):
        result = repair(V, F, axis, mask, mode=args.mode,
                        want_piece=args.piece_out is not None,
                        want_profile=args.profile_svg is not None, rng=args.seed,
                        stitch={"auto": "auto", "always": True, "never": False}[args.stitch],
                        progress=progress)
    summary, skipped, written = _write_repair(args, result, notes)
    if not args.quiet:
        for line in skipped:
            print(line, file=sys.stderr)
        fill = summary["meshes"]["fill"]
        line = f"{args.mode} repair: fill of {fill['faces'] if fill else 0} triangles"
        if result.coverage is not None:
            line += f", coverage {result.coverage[0]:.0%} -> {result.coverage[1]:.0%}"
        print(f"{line}, {result.timings['total']:.1f} s; wrote "
              f"{', '.join(str(p) for p in written)}", file=sys.stderr)
    return EXIT_OK


def _axis_and_support(args, V, F, progress):
    """The axis, why there is none, and the support mask for `repair`: given or detected.

    Returns (axis, reason, mask, progress), the progress narrowed to what is left
    for the repair after a detection.
    """
    if args.axis_json is not None:
        axis, reason, support = _axis_from_json(args.axis_json)
        mask = None
        if axis is not None and args.support_npy is not None:
            mask = _load_support(args.support_npy, len(V)) >= support["threshold"]
        elif axis is not None:
            from .support import symmetric_support

            with _about(args.mesh):
                mask = symmetric_support(V, axis, F=F, **support).mask
        return axis, reason, mask, progress
    from .detect import detect_axis
    from .progress import sub_progress

    with _about(args.mesh):
        found = detect_axis(V, F, rng=args.seed, progress=sub_progress(progress, 0.0, 0.3))
    return found.axis, found.reason, found.support_mask, sub_progress(progress, 0.3, 1.0)


def _write_repair(args, result, notes):
    """Write the asked-for outputs of a repair, all or none: (summary, skipped, written)."""
    from .profile_svg import profile_svg

    skipped = []
    with OutputSet() as out:
        out.mesh(args.out, *(result.stitched or result.repaired))
        for option, path, mesh in [("--fill-out", args.fill_out, result.fill),
                                   ("--piece-out", args.piece_out, result.piece)]:
            if path is None:
                continue
            if mesh is None or len(mesh[1]) == 0:
                skipped.append(f"{option} not written: nothing is missing, the fill is empty")
            else:
                out.mesh(path, *mesh)
        if args.profile_svg is not None:
            if result.profile is None:
                skipped.append("--profile-svg not written: no profile could be extracted")
            else:
                out.text(args.profile_svg, profile_svg(result.profile, units=args.units,
                                                       title=args.mesh.stem))
        summary = _with_notes(result.summary(), notes, skipped)
        if args.json is not None:
            out.json(args.json, summary)
    return summary, skipped, out.written


def main(argv=None):
    """Parse `argv` and run the subcommand under the exit contract (`core.command`)."""
    args = build_parser().parse_args(argv)
    return run_command(args.run, args)
