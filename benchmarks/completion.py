"""Completion of broken pots by the repair modes, with the paper's measure (eq. 6).

Intact solid pots from `core.synthetic` (vase, bowl, bottle, jar; without
and with a handle; irregular triangulation, about 50k vertices) are broken
by knocking out rough chunks at three damage levels. Each broken pot is
repaired with the true axis and its symmetric support, in revolve mode and,
if `core.repair_rotate` is available, in rotate mode. The table gives per
damage level and handle group the median E = vol(O ∩ C) / vol(O ∪ C) of the
input alone and of each repair, the median share of the missing volume won
back, (E_repair - E_input) / (1 - E_input), and the median seconds per
repair (without the support, which detection provides). It also times the
missing piece (`core.piece`) made from the revolve repair and counts how
many of them are watertight, and how well it matches the part knocked out
(IoU with the intact pot minus the broken one).

Run from the repository root::

    python benchmarks/completion.py
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.completion import CompletionReference, occupancy  # noqa: E402
from core.piece import missing_piece  # noqa: E402
from core.repair_revolve import is_watertight, repair_revolve  # noqa: E402
from core.synthetic import KINDS, break_pot, make_pot  # noqa: E402

# name: (fragments, chunk radius as a fraction of the diagonal)
DAMAGE = {"small": (1, 0.12), "medium": (2, 0.18), "severe": (3, 0.22)}


def support_function():
    """The support used, and its description for the table."""
    try:
        from core.support import symmetric_support
    except ImportError:
        return (lambda pot: ~pot.handle), "generator's handle-free mask (core.support missing)"
    return (
        lambda pot: symmetric_support(pot.V, pot.axis, F=pot.F).mask,
        "`core.support.symmetric_support` (default lambda = 1 % of the diagonal)",
    )


def rotate_function():
    """Rotate mode's repair as (V, F) -> (V, F), or None with the reason."""
    try:
        from core.repair_rotate import repair_rotate
    except ImportError as err:
        return None, f"rotate mode not run: core.repair_rotate is not available ({err})"

    def run(V, F, axis, mask, rng):
        result = repair_rotate(V, F, axis, mask, rng=rng)
        if isinstance(result, tuple):
            return result[0], result[1]
        for names in (("repaired_V", "repaired_F"), ("solid_V", "solid_F"), ("V", "F")):
            if all(hasattr(result, name) for name in names):
                return getattr(result, names[0]), getattr(result, names[1])
        raise TypeError(f"unexpected result of repair_rotate: {type(result).__name__}")

    return run, None


def median(values):
    values = [v for v in values if v is not None and np.isfinite(v)]
    return float(np.median(values)) if values else float("nan")


def cell(value, spec):
    """A table cell: the number formatted, or n/a when there is none."""
    return "n/a" if not np.isfinite(value) else format(value, spec)


def won_back(e_repair, e_input):
    return (e_repair - e_input) / (1.0 - e_input) if e_input < 1 else float("nan")


def detected_axis(pot, seed):
    """The axis and support `detect_axis` finds on the broken pot (None, None if none)."""
    from core.detect import detect_axis

    result = detect_axis(pot.V, pot.F, rng=seed)
    return result.axis, result.support_mask


def run_case(pot, level, seed, support, rotate, n_points, detect=False):
    fragments, size = DAMAGE[level]
    broken = break_pot(pot, fragments=fragments, size=size, rng=seed)
    reference = CompletionReference(pot.V, pot.F, n_points=n_points, rng=seed)
    row = {"vertices": len(broken.V), "e_input": reference.score(broken.V, broken.F)}
    if detect:
        axis, mask = detected_axis(broken, seed)
        if axis is None:
            # No axis: nothing is repaired, so the repair scores what the input scores.
            row.update(e_revolve=row["e_input"], e_solid=float("nan"), e_rotate=row["e_input"],
                       t_revolve=0.0, t_piece=0.0, t_rotate=0.0, piece_ok=False,
                       piece_iou=0.0)
            return row
        row["axis_error"] = axis.angle_to(broken.axis)
        broken = replace(broken, axis=axis)
    else:
        mask = support(broken)

    t0 = time.perf_counter()
    revolved = repair_revolve(broken.V, broken.F, broken.axis, mask, rng=seed)
    row["t_revolve"] = time.perf_counter() - t0
    row["e_revolve"] = reference.score(revolved.repaired_V, revolved.repaired_F)
    row["e_solid"] = reference.score(revolved.solid_V, revolved.solid_F)

    t0 = time.perf_counter()
    PV, PF = missing_piece(revolved.solid_V, revolved.solid_F, broken.V, broken.F)
    row["t_piece"] = time.perf_counter() - t0
    row["piece_ok"] = len(PF) > 0 and is_watertight(PF)
    # How well the piece matches what was knocked out: intact minus broken.
    missing = reference.inside & ~occupancy(broken.V, broken.F, reference.points)
    piece = occupancy(PV, PF, reference.points)
    row["piece_iou"] = float((missing & piece).sum() / max((missing | piece).sum(), 1))

    if rotate is not None:
        t0 = time.perf_counter()
        try:
            RV, RF = rotate(broken.V, broken.F, broken.axis, mask, seed)
            row["t_rotate"] = time.perf_counter() - t0
            row["e_rotate"] = reference.score(RV, RF)
        except Exception as err:  # a failing repair is a result, not a crash of the benchmark
            row["rotate_error"] = f"{type(err).__name__}: {err}"
    return row


def table(results):
    """Markdown table lines, one row per damage level and handle group."""
    columns = ["damage", "handles", "pots", "vertices", "E input", "E rotate", "E revolve",
               "min E revolve", "E solid", "won back rotate", "won back revolve", "s rotate",
               "s revolve", "s piece", "watertight pieces", "piece IoU"]
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for (level, handles), rows in results.items():
        e_in = [r["e_input"] for r in rows]
        e_rev = [r["e_revolve"] for r in rows]
        e_rot = [r.get("e_rotate") for r in rows]
        back_rot = [None if a is None else won_back(a, b) for a, b in zip(e_rot, e_in, strict=True)]
        back_rev = [won_back(a, b) for a, b in zip(e_rev, e_in, strict=True)]
        t_rev = [r["t_revolve"] for r in rows]
        cells = [
            f"{level} ({DAMAGE[level][0]} x {DAMAGE[level][1]:g})",
            str(handles),
            str(len(rows)),
            f"{median([r['vertices'] for r in rows]):.0f}",
            f"{median(e_in):.3f}",
            cell(median(e_rot), ".3f"),
            f"{median(e_rev):.3f}",
            f"{min(e_rev):.3f}",
            f"{median([r['e_solid'] for r in rows]):.3f}",
            cell(median(back_rot), ".2f"),
            f"{median(back_rev):.2f}",
            cell(median([r.get("t_rotate") for r in rows]), ".1f"),
            f"{median(t_rev):.1f} (max {max(t_rev):.1f})",
            f"{median([r['t_piece'] for r in rows]):.1f}",
            f"{sum(r['piece_ok'] for r in rows)}/{len(rows)}",
            f"{median([r['piece_iou'] for r in rows]):.2f}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--vertices", type=int, default=50_000)
    parser.add_argument("--points", type=int, default=400_000,
                        help="stratified points for the completion measure")
    parser.add_argument("--seeds", type=int, default=1, help="pots per kind and handle group")
    parser.add_argument("--axis", choices=("true", "detected"), default="true",
                        help="repair about the true axis and its support, or about the axis "
                             "and support that detect_axis finds on the broken pot")
    parser.add_argument("--out", type=Path, default=None,
                        help="default: benchmarks/results/completion.md, or "
                             "completion_detected.md with --axis detected")
    args = parser.parse_args()
    detect = args.axis == "detected"
    if args.out is None:
        name = "completion_detected.md" if detect else "completion.md"
        args.out = ROOT / "benchmarks" / "results" / name

    support, support_name = support_function()
    rotate, rotate_note = rotate_function()
    results = {}
    for handles in (0, 1):
        for kind in KINDS:
            for seed in range(args.seeds):
                pot = make_pot(kind, rng=100 * handles + seed, n_vertices=args.vertices,
                               handles=handles)
                for level in DAMAGE:
                    row = run_case(pot, level, seed + 1, support, rotate, args.points, detect)
                    results.setdefault((level, handles), []).append(row)
                    print(f"{kind:6s} handles={handles} {level:6s} "
                          + " ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                                     for k, v in row.items()), flush=True)

    lines = table(results)
    worse = sum(
        r["e_revolve"] < r["e_input"] for rows in results.values() for r in rows
    )
    errors = [r["rotate_error"] for rows in results.values() for r in rows if "rotate_error" in r]
    axis_errors = [r["axis_error"] for rows in results.values() for r in rows if "axis_error" in r]
    n_cases = sum(len(rows) for rows in results.values())
    no_axis = n_cases - len(axis_errors)
    machine = (f"{os.cpu_count()} cores ({platform.machine()}), Python "
               f"{platform.python_version()}, numpy {np.__version__}")
    command = "python benchmarks/completion.py " + " ".join(sys.argv[1:])
    text = "\n".join(
        [
            "# Completion of broken pots (paper, eq. 6)",
            "",
            f"Machine: {machine}. Command: `{command.strip()}`.",
            "",
            f"Pots: {', '.join(KINDS)}, {args.seeds} per kind and handle group, about "
            f"{args.vertices} vertices, irregular triangulation; broken with "
            "`core.synthetic.break_pot` (fragments x chunk radius as a fraction of the "
            "diagonal). "
            + ("Axis and support: those `core.detect.detect_axis` finds on the broken pot "
               "(default method; a pot with no axis found counts as not repaired). "
               if detect else f"Axis: the true one. Support: {support_name}. ")
            + f"E from "
            f"{args.points} stratified points, winding number occupancy. Medians per row; "
            "won back = (E_repair - E_input) / (1 - E_input); seconds per repair exclude "
            "the support; the piece is made from the revolve repair (piece IoU: against the "
            "intact pot minus the broken one, on the same points). E revolve scores the "
            "repaired output (the revolved solid beside the input, overlapping: handles "
            "and detail kept); E solid the revolved solid alone.",
            "",
            *lines,
            "",
            f"Revolve repairs worse than their input: {worse}.",
            *([f"Detected axes: median error {median(axis_errors):.3f} deg, "
               f"largest {max(axis_errors, default=float('nan')):.3f} deg; "
               f"no axis found on {no_axis} of {n_cases} pots."] if detect else []),
            rotate_note or f"Rotate mode failures: {len(errors)}"
            + (f" (first: {errors[0]})" if errors else ""),
            "",
        ]
    )
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)


if __name__ == "__main__":
    main()
