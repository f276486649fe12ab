"""Command line: `python -m core detect MESH ...` (a stable contract for batch runs).

Exit status 0 when the analysis ran (an axis found, or reliably not found),
2 with a one-line message on stderr for unreadable or invalid input.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .meshio import read_mesh

EXIT_OK = 0
EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        sys.exit(EXIT_BAD_INPUT)


def build_parser():
    parser = _Parser(prog="python -m core",
                     description="Axis of revolution of damaged pottery scans.")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    detect = commands.add_parser("detect", help="find the generator axis and the symmetric support")
    detect.add_argument("mesh", type=Path, help="OBJ, PLY, OFF or STL file")
    detect.add_argument("--json", type=Path, help="write the result here (default: stdout)")
    detect.add_argument("--support-npy", type=Path, help="write the per-vertex support (.npy)")
    detect.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    detect.add_argument("--paper", action="store_true",
                        help="the paper's method and parameters (slow: 300 eigenpairs)")
    detect.add_argument("--descriptor", help="surface function: hks, wks, iks or curvature")
    detect.add_argument("--quiet", action="store_true", help="no progress on stderr")
    detect.set_defaults(run=run_detect)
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


def run_detect(args):
    from .detect import detect_axis

    V, F = read_mesh(args.mesh)
    result = detect_axis(V, F, method="paper" if args.paper else "default",
                         descriptor=args.descriptor, rng=args.seed,
                         progress=_progress(args.quiet))
    doc = json.dumps(result.to_json(), indent=2)
    if args.json is None:
        print(doc)
    else:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(doc + "\n")
    if args.support_npy is not None:
        args.support_npy.parent.mkdir(parents=True, exist_ok=True)
        np.save(args.support_npy, result.support.astype(np.float64))
    if not args.quiet:
        if result.axis is None:
            print(f"no axis: {result.reason}", file=sys.stderr)
        else:
            d, p = result.axis.direction, result.axis.point
            print(f"axis direction {np.round(d, 4).tolist()} through {np.round(p, 4).tolist()}, "
                  f"confidence {result.confidence:.2f}", file=sys.stderr)
    return EXIT_OK


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:
        print(f"error: {err.strerror or err}: {getattr(err, 'filename', '')}", file=sys.stderr)
        return EXIT_BAD_INPUT
