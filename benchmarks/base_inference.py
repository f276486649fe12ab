"""A base lost all round with nothing below: the repair with and without `complete_base`.

Two sources of broken vessels, each with a known intact answer:

- generated pots (`devtools.synthetic.make_pot`, every kind, without and
  with a handle) that lost a band from below the base up to a ragged break
  line at a given share of the height (`break_band(pot, -0.06, height)`);
- the public real scans of `benchmarks/data/real/` (every vessel that is a
  surface of revolution), whose bottom band up to a given share of the
  height is cut off by a plane square to the reference axis (the base end
  is the end with surface near the axis: the other is the open rim).

Each is repaired about its true (reference) axis and the support
`core.support.symmetric_support` finds, in auto and revolve mode, once with
the default settings and once with ``complete_base=True``, and scored as
`benchmarks/completion.py` scores: E = vol(O ∩ C) / vol(O ∪ C) on stratified
points (winding number occupancy) of the repaired mesh against the intact
one; won back = (E_repair - E_input) / (1 - E_input). Where the surviving
surface already shows the floor at some angle (the profile has a base without
inference) both runs are the same and the second is not repeated.

Run from the repository root::

    python benchmarks/base_inference.py                       # generated and real
    python benchmarks/base_inference.py --source generated --kinds vase --handles 0
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import command, machine, markdown_table, write_result  # noqa: E402
from core.completion import CompletionReference  # noqa: E402
from core.repair import Repairer  # noqa: E402
from core.support import symmetric_support  # noqa: E402
from devtools.synthetic import KINDS, break_band, make_pot  # noqa: E402

DATA = ROOT / "benchmarks" / "data" / "real"
MODES = ("auto", "revolve")
GENERATED_HEIGHTS = (0.05, 0.07, 0.10, 0.15, 0.20, 0.25)
REAL_HEIGHTS = (0.07, 0.15, 0.25)


def won_back(e_repair, e_input):
    return (e_repair - e_input) / (1.0 - e_input)


def base_up_direction(V, axis):
    """Unit vector along `axis` from the base to the rim: the base end has surface near the axis.

    An `Axis` keeps a canonical sign of its own, so the way up is returned as a vector.
    """
    d = np.asarray(axis.direction, dtype=float)
    d = d / np.linalg.norm(d)
    X = V - axis.point
    h = X @ d
    r = np.linalg.norm(X - h[:, None] * d, axis=1)
    lo, hi = h.min(), h.max()
    near = r < 0.3 * r.max()
    at_low = np.sum(near & (h < lo + 0.05 * (hi - lo)))
    at_high = np.sum(near & (h > hi - 0.05 * (hi - lo)))
    return -d if at_high > at_low else d


def cut_bottom(V, F, point, up, share):
    """The faces of (V, F) whose centroid lies above `share` of the height along `up`.

    Returns the vertices used and the faces re-indexed into them.
    """
    h = (V - point) @ np.asarray(up, dtype=float)
    lo, hi = h.min(), h.max()
    kept = F[h[F].mean(axis=1) > lo + share * (hi - lo)]
    used = np.unique(kept)
    index = np.full(len(V), -1)
    index[used] = np.arange(len(used))
    return V[used], index[kept]


def generated_cases(kinds, handles, heights, n_vertices):
    """(source, name, height, intact (V, F), broken (V, F), axis) of the generated pots."""
    for group in handles:
        for kind in kinds:
            pot = make_pot(kind, rng=100 * group, n_vertices=n_vertices, handles=group)
            for height in heights:
                broken = break_band(pot, -0.06, height, rng=1)
                yield ("generated", f"{kind}, handles={group}", height, (pot.V, pot.F),
                       (broken.V, broken.F), pot.axis)


def real_cases(names, heights):
    """The same for the real scans, their bottom cut off by a plane."""
    from benchmarks.real_scans import load_index, load_scan

    records, _ = load_index(DATA)
    by_name = {record["file"].rsplit(".", 1)[0]: record for record in records
               if record.get("revolution", True)}
    unknown = sorted(set(names or ()) - set(by_name))
    if unknown:
        raise ValueError(f"unknown real scan(s): {', '.join(unknown)}")
    for stem in names or by_name:
        record = by_name[stem]
        scan = load_scan(record, DATA)
        up = base_up_direction(scan.V, scan.axis)
        for height in heights:
            yield ("real", f"{stem} ({record['kind']})", height, (scan.V, scan.F),
                   cut_bottom(scan.V, scan.F, scan.axis.point, up, height), scan.axis)


def run_case(intact, broken, axis, n_points, seed):
    """Won back per mode with the default settings and with complete_base=True."""
    reference = CompletionReference(*intact, n_points=n_points, rng=seed)
    V, F = broken
    row = {"e_input": reference.score(V, F)}
    repairer = Repairer(V, F, axis, symmetric_support(V, axis, F=F).mask)
    for mode in MODES:
        seen = None
        for inferred in (False, True):
            key = f"{mode}_{'on' if inferred else 'off'}"
            if inferred and seen:
                row[key] = row[f"{mode}_off"]
                continue
            try:
                result = repairer.run(mode=mode, rng=seed, complete_base=inferred)
            except ValueError as err:
                row[key], row[f"error_{key}"] = 0.0, str(err)
                continue
            row[key] = won_back(reference.score(*result.repaired), row["e_input"])
            if not inferred:
                seen = result.profile is not None and result.profile.has_base
                row["base_seen"] = bool(seen)
    return row


def summary_rows(rows):
    """Table rows: per source and height, the cases, the floors seen, won back off and on."""
    out = []
    for source in ("generated", "real"):
        for height in sorted({r["height"] for r in rows if r["source"] == source}):
            group = [r for r in rows if r["source"] == source and r["height"] == height]
            cells = [source, f"{height:.2f}", len(group),
                     sum(r["base_seen"] for r in group),
                     f"{np.median([r['e_input'] for r in group]):.3f}"]
            for mode in MODES:
                for state in ("off", "on"):
                    values = [r[f"{mode}_{state}"] for r in group]
                    below = sum(v < 0 for v in values)
                    cells.append(f"{np.median(values):.2f} ({min(values):+.2f}, {below} below)")
            out.append(cells)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--source", choices=("generated", "real", "both"), default="both")
    parser.add_argument("--heights", type=float, nargs="*", default=None,
                        help="shares of the height lost (default: 0.05-0.25 generated, "
                             "0.07, 0.15, 0.25 real)")
    parser.add_argument("--kinds", nargs="*", choices=KINDS, default=list(KINDS))
    parser.add_argument("--handles", type=int, nargs="*", default=[0, 1])
    parser.add_argument("--scans", nargs="*", default=None,
                        help="real scan names, run in this order (default: all)")
    parser.add_argument("--vertices", type=int, default=20_000)
    parser.add_argument("--points", type=int, default=100_000)
    parser.add_argument("--rows-json", type=Path, default=None,
                        help="also save the per-case rows here")
    parser.add_argument("--from-json", type=Path, nargs="*", default=None,
                        help="make the table from saved rows instead of running")
    parser.add_argument("--out", type=Path, default=Path("base_inference.md"))
    args = parser.parse_args()

    cases = []
    if args.source in ("generated", "both"):
        cases.append(generated_cases(args.kinds, args.handles,
                                     args.heights or GENERATED_HEIGHTS, args.vertices))
    if args.source in ("real", "both"):
        cases.append(real_cases(args.scans, args.heights or REAL_HEIGHTS))
    rows = []
    t0 = time.process_time()
    if args.from_json:
        cases = []
        rows = [row for path in args.from_json for row in json.loads(path.read_text())]
    for source_cases in cases:
        for source, name, height, intact, broken, axis in source_cases:
            row = run_case(intact, broken, axis, args.points, seed=1)
            row.update(source=source, name=name, height=height)
            rows.append(row)
            print(f"{source:9s} {name:40s} {height:.2f} E {row['e_input']:.3f} seen "
                  f"{row['base_seen']!s:5s} " + " ".join(
                      f"{m}_{s} {row[f'{m}_{s}']:+.2f}" for m in MODES for s in ("off", "on")),
                  flush=True)
            if args.rows_json is not None:
                args.rows_json.write_text(json.dumps(rows, indent=1))
    header = ["source", "height lost", "cases", "floor seen", "E input"] + [
        f"won back {m} {'default' if s == 'off' else 'complete_base'} (worst, below input)"
        for m in MODES for s in ("off", "on")]
    worst = [f"- {r['source']} {r['name']} {r['height']:.2f}: "
             + ", ".join(f"{m} {s} {r[f'{m}_{s}']:+.2f}" for m in MODES for s in ("off", "on")
                         if r[f"{m}_{s}"] < 0)
             for r in rows if any(r[f"{m}_{s}"] < 0 for m in MODES for s in ("off", "on"))]
    text = "\n".join([
        "# A base lost all round with nothing below: default against complete_base=True",
        "",
        f"Machine: {machine()}. Command: `{command('base_inference.py')}`."
        + (" Rows from: " + ", ".join(f"`{path.name}`" for path in args.from_json) + "."
           if args.from_json else f" CPU time {time.process_time() - t0:.0f} s."),
        "",
        f"Generated pots: {args.vertices} vertices, every kind, "
        + ("" if args.from_json else f"handles {', '.join(map(str, args.handles))}, ")
        + "band from -0.06 to the height lost "
        "(ragged break line). Real scans: the bottom band cut off by a plane square to the "
        f"reference axis. Axis: the true (reference) one; E from {args.points} points. "
        "Won back: median over the cases (worst, and how many scored below their input). "
        "'floor seen': cases where the surviving surface shows the floor at some angle, so "
        "the profile has a base without inference and both settings give the same repair.",
        "",
        *markdown_table(header, summary_rows(rows)),
        "",
        "Cases below their input:" if worst else "No case below its input.",
        *worst,
        "",
    ])
    print(text)
    write_result(args.out, text)


if __name__ == "__main__":
    main()
