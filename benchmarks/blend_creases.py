"""The copies' blend with and without its crease, normal and outlier tests, on closed broken pots.

A closed scan of a broken pot has no boundary at its break: its wall turns,
at a crease, onto the break face. The non-rigid ICP that blends each rotated
copy (`core.repair_rotate`) drops correspondences on the target's boundary;
without more, copy vertices just past a break matched the crease's edge or
an oblique break face and were pulled off the wall. This script repairs the
same broken pots (`devtools.synthetic.fracture_pot` by default, as in
`benchmarks/completion.py`) about the axis `core.detect.detect_axis` finds,
once per setting of ``crease_angle``, ``normal_angle`` and ``outlier_factor``
(the detection run once per pot), and prints E (the paper's eq. 6) per setting.
An old sherd's break is worn round ("fractured worn"): no crease tells it, and
the outlier test is what keeps copies on the wall there.

Run from the repository root::

    python benchmarks/blend_creases.py
    python benchmarks/blend_creases.py --damage severe --settings none:60 60:60
    python benchmarks/blend_creases.py --damage "fractured worn" --settings 60:60 60:60:5
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import command, machine, markdown_table, write_result  # noqa: E402
from benchmarks.completion import DAMAGE, detected_axis, median, won_back  # noqa: E402
from core.completion import CompletionReference  # noqa: E402
from core.repair import Repairer  # noqa: E402
from devtools.synthetic import KINDS, make_pot  # noqa: E402


def parse_setting(text):
    """'crease:normal[:outlier]' -> (crease_angle, normal_angle, outlier_factor).

    Angles in degrees, 'none' for no crease test; without an outlier factor,
    no outlier test (the blend as it was before that test, the paper's).
    """
    crease, normal, *outlier = text.split(":")
    return ((None if crease == "none" else float(crease)), float(normal),
            float(outlier[0]) if outlier and outlier[0] != "none" else None)


def label(setting):
    crease, normal, outlier = setting
    text = f"crease {'off' if crease is None else f'{crease:g}'}, normal {normal:g}"
    # The rows saved before the outlier test carry the labels without it.
    return text if outlier is None else f"{text}, outlier {outlier:g}"


def run(damages, kinds, handles, settings, modes, n_vertices, n_points, progress=print):
    """One row (a dict) per broken pot: E of the input and of each mode per setting."""
    rows = []
    for handle_count in handles:
        for kind in kinds:
            pot = make_pot(kind, rng=100 * handle_count, n_vertices=n_vertices,
                           handles=handle_count)
            reference = CompletionReference(pot.V, pot.F, n_points=n_points, rng=1)
            for damage in damages:
                broken = DAMAGE[damage][1](pot, 1)
                row = {"kind": kind, "handles": handle_count, "damage": damage,
                       "vertices": len(broken.V),
                       "e_input": reference.score(broken.V, broken.F)}
                axis, mask = detected_axis(broken, 1)
                if axis is None:
                    row["no_axis"] = True
                    rows.append(row)
                    continue
                repairer = Repairer(broken.V, broken.F, axis, mask)
                for setting in settings:
                    crease, normal, outlier = setting
                    for mode in modes:
                        start = time.process_time()
                        result = repairer.run(mode=mode, rng=1, stitch=False,
                                              crease_angle=crease, normal_angle=normal,
                                              outlier_factor=outlier)
                        key = f"{mode} {label(setting)}"
                        row[f"e {key}"] = reference.score(*result.repaired)
                        row[f"cpu {key}"] = time.process_time() - start
                rows.append(row)
                progress(json.dumps(row))
    return rows


def table(rows, damages, settings, modes):
    header = ["damage", "handles", "pots", "E input"]
    for mode in modes:
        header += [f"won back {mode}, {label(s)} (worst, below input)" for s in settings]
        header += [f"CPU s {mode}, {label(s)}" for s in settings]
    body = []
    for damage in damages:
        for handle_count in sorted({r["handles"] for r in rows}):
            sel = [r for r in rows if r["damage"] == damage and r["handles"] == handle_count
                   and not r.get("no_axis")]
            if not sel:
                continue
            cells = [damage, handle_count, len(sel), f"{median([r['e_input'] for r in sel]):.3f}"]
            for mode in modes:
                for s in settings:
                    key = f"{mode} {label(s)}"
                    back = [won_back(r[f"e {key}"], r["e_input"]) for r in sel]
                    below = sum(r[f"e {key}"] < r["e_input"] for r in sel)
                    cells.append(f"{median(back):.2f} ({min(back):+.2f}, {below} below)")
                cells += [f"{median([r[f'cpu {mode} {label(s)}'] for r in sel]):.1f}"
                          for s in settings]
            body.append(cells)
    return markdown_table(header, body)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--damage", nargs="*", choices=list(DAMAGE),
                        default=["fractured small", "fractured severe"])
    parser.add_argument("--kinds", nargs="*", choices=KINDS, default=list(KINDS))
    parser.add_argument("--handles", type=int, nargs="*", default=[0, 1])
    parser.add_argument("--settings", nargs="*", default=["none:60", "60:60", "60:45"],
                        help="crease_angle:normal_angle[:outlier_factor] per setting ('none': "
                             "no crease test; no outlier factor: no outlier test)")
    parser.add_argument("--modes", nargs="*", choices=("auto", "rotate"), default=["auto"])
    parser.add_argument("--vertices", type=int, default=50_000)
    parser.add_argument("--points", type=int, default=100_000)
    parser.add_argument("--rows-json", type=Path, default=None)
    parser.add_argument("--from-json", type=Path, nargs="*", default=None,
                        help="make the table from saved rows (of runs split over several "
                             "processes) instead of running")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" /
                        "blend_creases.md")
    args = parser.parse_args(argv)
    settings = [parse_setting(s) for s in args.settings]
    if args.from_json:
        rows = [row for path in args.from_json for row in json.loads(path.read_text())]
    else:
        rows = run(args.damage, args.kinds, args.handles, settings, args.modes, args.vertices,
                   args.points)
        if args.rows_json is not None:
            args.rows_json.write_text(json.dumps(rows, indent=1))
    lines = table(rows, args.damage, settings, args.modes)
    print("\n".join(lines))
    per_pot = [f"- {r['kind']}, handles={r['handles']}, {r['damage']}: E input {r['e_input']:.4f}; "
               + "; ".join(f"{label(s)} {r[f'e {m} {label(s)}']:.4f}"
                           for m in args.modes for s in settings)
               for r in rows if not r.get("no_axis")]
    text = "\n".join([
        "# The copies' blend: its correspondence tests on closed broken pots",
        "",
        f"Machine: {machine()}. Command: `{command('blend_creases.py', argv)}`.",
        "",
        f"Pots from `devtools.synthetic.make_pot` (about {args.vertices} vertices), broken as "
        "the rows of `benchmarks/completion.py` of the same name, repaired about the axis and "
        "support `core.detect.detect_axis` finds, unstitched; E from "
        f"{args.points} stratified points. Won back = (E_repair - E_input) / (1 - E_input), "
        "median over the pots (the worst, and how many scored below their input). 'crease "
        "off' drops correspondences on the target's boundary only; 'crease 60' also on edges "
        "whose faces' normals differ by over 60 degrees; 'normal' is the largest angle "
        "between matched normals; 'outlier' drops matches farther than that many times the "
        "median distance of the copy's first matches (none given: no such test).",
        "",
        *lines,
        "",
        "Per pot:",
        "",
        *per_pot,
    ])
    write_result(args.out, text)


if __name__ == "__main__":
    main()
