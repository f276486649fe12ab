"""Axis accuracy on public real scans of ceramic vessels, whole and cut.

Every scan of benchmarks/data/real/ (see its README: provenance, licence and
how the reference axes were made) is cut as the synthetic benchmark does
(`benchmarks/axis_accuracy.py`: a random cube slid through it until about
the level's share of the area remains, then one chunk broken out; nothing
is cut at 100 %), then posed at random (seeded rotation, log-uniform scale
0.3-3, translation of about one diagonal). The default detector, the
paper's path and the robust normal-line fit then estimate the axis side by
side.

Success: angle < 2 deg and offset < 1 % of the diagonal of the cut piece
(the offset is the distance of the estimated axis from the reference near
the piece's centroid). The outcome of each case is one of: success, miss
(an axis outside the tolerance), no axis (the method declined, with its
reason), NaN refusal (a ValueError about non-finite values: a valid scan
refused as bad input, issue 8), other refusal (another ValueError) or
exception (anything else). The table counts them per method and level;
the list below it names every case that did not succeed.

Run from the repository root::

    python benchmarks/real_scans.py            # all scans, about 15 min on 2 cores
    python benchmarks/real_scans.py --quick    # 5 scans, about a minute
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
from pathlib import Path

import igl
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import command, machine, write_result  # noqa: E402
from core.axis import Axis  # noqa: E402
from core.normal_line_fit import normal_line_axis_mesh  # noqa: E402
from devtools.synthetic import Pot, add_noise, break_pot, cut_pot, random_pose  # noqa: E402

DATA = ROOT / "benchmarks" / "data" / "real"
LEVELS = (1.0, 0.5, 0.25)
# Harder conditions (--hard), each a label and how the scan is damaged:
# - "15%": cut to 15 % as the levels are (a small piece of the vessel);
# - "25% noisy": cut to 25 %, then scanner noise along the normals (0.3 of the
#   mean edge length: a coarse hand-held scanner);
# - "holes": whole, with 8 small holes knocked through (unscanned patches);
# - "handle quarter": the quarter of the turn around the handle, from rim to
#   base (handled scans only): the handle is a large share of what remains.
HARD = ("15%", "25% noisy", "holes", "handle quarter")
SCANNER_NOISE = 0.3
HARD_TEXT = (
    "Harder conditions instead: '15%' cut to 15 % as above; '25% noisy' cut to 25 %, then "
    f"noise along the normals of {SCANNER_NOISE:g} of the mean edge length; 'holes' whole "
    "with 8 small holes knocked through (3 % of the diagonal); 'handle quarter' the quarter "
    "of the turn centred on the handle, rim to base (handled scans only). ")
SUCCESS_ANGLE = 2.0  # degrees
SUCCESS_OFFSET = 0.01  # fraction of the diagonal
OUTCOMES = ("success", "miss", "no axis", "NaN refusal", "other refusal", "exception")
# A flower pot, two handled vessels, an urn and the lowest-resolution plate.
QUICK_SCANS = ("container_sb9", "mug_classic_blue", "pitcher_white", "urn_natural",
               "salad_plate_turquoise")


def _detector(method):
    from core.detect import detect_axis

    def run(V, F, rng):
        result = detect_axis(V, F, method=method, rng=rng)
        return result.axis, result.reason

    return run


METHODS = {
    "detect": lambda: _detector("default"),
    "detect_paper": lambda: _detector("paper"),
    "normal_lines": lambda: (lambda V, F, rng: (normal_line_axis_mesh(V, F, rng=rng), None)),
}


def load_index(data=DATA):
    """The scans of the collection and the regression scans: two lists of dicts."""
    doc = json.loads((data / "scans.json").read_text())
    return doc["scans"], doc.get("regression", [])


def load_scan(record, data=DATA):
    """The scan of `record` as a `Pot` whose axis is the reference axis."""
    V, F = igl.read_triangle_mesh(str(data / record["file"]))
    V = np.asarray(V, dtype=float)
    return Pot(V=V, F=np.asarray(F, dtype=np.int64), axis=Axis.from_dict(record["axis"]),
               handle=np.zeros(len(V), dtype=bool), name=record["file"])


def round_significant(V, digits):
    """`V` with each coordinate rounded to `digits` significant digits (as ``%.{digits}g``)."""
    return np.char.mod(f"%.{digits}g", V).astype(float)


def handle_quarter(scan):
    """The quarter of the turn about the reference axis centred on the handle.

    The handle is where the surface stands out farthest from the body: the
    vertex whose distance from the axis most exceeds the median at its height.
    """
    axis = scan.axis
    d = scan.V - axis.point
    h = d @ axis.direction
    radial = d - np.outer(h, axis.direction)
    r = np.linalg.norm(radial, axis=1)
    bins = np.clip(((h - h.min()) / np.ptp(h) * 20).astype(int), 0, 19)
    median = np.array([np.median(r[bins == b]) if np.any(bins == b) else 0.0
                       for b in range(20)])
    e1 = radial[np.argmax(r - median[bins])]
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis.direction, e1)
    C = scan.V[scan.F].mean(axis=1) - axis.point
    theta = np.arctan2(C @ e2, C @ e1)
    keep = np.abs(theta) < np.pi / 4
    used, F = np.unique(scan.F[keep], return_inverse=True)
    return Pot(V=scan.V[used], F=F.reshape(-1, 3), axis=axis, handle=scan.handle[used],
               name=f"{scan.name}, handle quarter")


def make_case(scan, level, rng, digits=6):
    """The scan cut to about `level` of its area (as `axis_accuracy.make_case`), posed.

    `level` is a fraction of the area or one of the `HARD` labels. `digits`
    > 0 rounds the posed coordinates to that many significant digits.
    """
    area = igl.doublearea(scan.V, scan.F).sum()
    if level == "handle quarter":
        scan = handle_quarter(scan)
    elif level == "holes":
        scan = break_pot(scan, fragments=8, size=0.03, rng=rng)
    elif isinstance(level, str):
        keep = {"15%": 0.15, "25% noisy": 0.25}[level]
        scan = cut_pot(scan, keep=keep + 0.01, rng=rng)
        scan = break_pot(scan, fragments=1, size=0.08, rng=rng)
        if level == "25% noisy":
            scan = add_noise(scan, SCANNER_NOISE, rng=rng)
    elif level < 1.0:
        scan = cut_pot(scan, keep=min(0.95, level + 0.01), rng=rng)
        scan = break_pot(scan, fragments=1, size=0.08, rng=rng)
    kept = igl.doublearea(scan.V, scan.F).sum() / area
    posed = random_pose(scan, rng=rng)
    if digits > 0:
        posed.V = round_significant(posed.V, digits)
    return posed, kept


def classify(run, V, F, truth, rng):
    """Run one method on one case: (outcome, angle, offset, detail, seconds)."""
    diag = float(np.linalg.norm(np.ptp(V, axis=0)))
    start = time.perf_counter()
    try:
        axis, reason = run(V, F, rng)
    except ValueError as err:
        seconds = time.perf_counter() - start
        kind = "NaN refusal" if "finite" in str(err) or "nan" in str(err).lower() else \
            "other refusal"
        return kind, None, None, str(err).splitlines()[0], seconds
    except Exception as err:  # a crash is a finding, not a reason to stop the benchmark
        seconds = time.perf_counter() - start
        where = traceback.extract_tb(err.__traceback__)[-1]
        return ("exception", None, None,
                f"{type(err).__name__}: {err} ({Path(where.filename).name}:{where.lineno})",
                seconds)
    seconds = time.perf_counter() - start
    if axis is None:
        return "no axis", None, None, reason or "no reason given", seconds
    angle = axis.angle_to(truth)
    offset = axis.offset_to(truth, V.mean(axis=0)) / diag
    ok = angle < SUCCESS_ANGLE and offset < SUCCESS_OFFSET
    return ("success" if ok else "miss"), angle, offset, \
        f"{angle:.2f} deg, {100 * offset:.2f} %", seconds


def _run_case(methods, record, level, posed, kept, rngs, cases, progress):
    for m, method in methods.items():
        outcome, angle, offset, detail, seconds = classify(
            method, posed.V, posed.F, posed.axis, np.random.default_rng(rngs))
        cases.append({"scan": record["file"], "kind": record["kind"],
                      "handle": record["handle"], "level": level, "kept": kept,
                      "vertices": len(posed.V), "method": m, "outcome": outcome,
                      "angle": angle, "offset": offset, "detail": detail, "seconds": seconds})
    label = _label(level)
    progress(f"{record['file']:28s} {label:>8s} {len(posed.V):6d} v  " + "  ".join(
        f"{c['method']}: {c['outcome']}" for c in cases[-len(methods):]))


def _label(level):
    if level is None:
        return "as given"
    return level if isinstance(level, str) else f"{level:.0%}"


def run(records, names, levels, seed, data=DATA, digits=6, regression=(), progress=print,
        only=None):
    """Every (scan, level) case under every method; returns one dict per (case, method).

    The `regression` scans run once each, as given (their level is None).
    `only` (file stems) restricts the scans run; each case is seeded by the
    scan's place in `records`, so a restricted run repeats the full run's cases.
    """
    methods = {m: METHODS[m]() for m in names}
    cases = []
    for si, record in enumerate(records):
        if only and Path(record["file"]).stem not in only:
            continue
        scan = load_scan(record, data)
        for level in levels:
            if level == "handle quarter" and not record["handle"]:
                continue
            li = (LEVELS if level in LEVELS else HARD if level in HARD else levels).index(level)
            rng = np.random.default_rng([seed, si, li])
            try:
                posed, kept = make_case(scan, level, rng, digits)
            except ValueError as err:  # the cut left nothing usable: say so, count nothing
                progress(f"{record['file']} at {_label(level)}: no case ({err})")
                continue
            _run_case(methods, record, level, posed, kept, [seed, si, li, 1], cases, progress)
    for ri, record in enumerate(regression):
        _run_case(methods, record, None, load_scan(record, data), 1.0, [seed, 10**6 + ri, 1],
                  cases, progress)
    return cases


def summary(cases, names, levels):
    rows = []
    for m in names:
        for level in (*levels, None):
            sel = [c for c in cases if c["method"] == m and c["level"] == level]
            if not sel:
                continue
            counts = {o: sum(c["outcome"] == o for c in sel) for o in OUTCOMES}
            angles = np.array([90.0 if c["angle"] is None else c["angle"] for c in sel])
            offsets = np.array([np.inf if c["offset"] is None else c["offset"] for c in sel])
            rows.append({"method": m, "level": level, "cases": len(sel), **counts,
                         "median_angle": float(np.median(angles)),
                         "p90_angle": float(np.percentile(angles, 90)),
                         "median_offset": float(np.median(offsets)),
                         "seconds": float(np.median([c["seconds"] for c in sel])),
                         "vertices": int(np.median([c["vertices"] for c in sel])),
                         "kept": float(np.median([c["kept"] for c in sel]))})
    return rows


def table(rows):
    lines = ["| method | level | area kept | vertices | cases | success | miss | no axis "
             "| NaN refusal | other refusal | exception | median angle (deg) "
             "| 90th pct angle (deg) | median offset (% diag) | median time (s) |",
             "|---" * 15 + "|"]
    for r in rows:
        lines.append(
            f"| {r['method']} | {_label(r['level'])} "
            f"| {r['kept']:.0%} | {r['vertices']} "
            f"| {r['cases']} | {r['success'] / r['cases']:.0%} ({r['success']}) | {r['miss']} "
            f"| {r['no axis']} | {r['NaN refusal']} | {r['other refusal']} | {r['exception']} "
            f"| {r['median_angle']:.3f} | {r['p90_angle']:.3f} | {100 * r['median_offset']:.3f} "
            f"| {r['seconds']:.2f} |")
    return "\n".join(lines)


def failures(cases):
    lines = []
    for c in cases:
        if c["outcome"] != "success":
            lines.append(f"- {c['method']}, {c['scan']} ({c['kind']}"
                         f"{', handle' if c['handle'] else ''}) "
                         + ("as given" if c["level"] is None else f"at {_label(c['level'])}")
                         + ", "
                         f"{c['vertices']} vertices: {c['outcome']}: {c['detail']}")
    return "\n".join(lines) if lines else "None."


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help=f"only {len(QUICK_SCANS)} scans (about a minute)")
    parser.add_argument("--scans", default="",
                        help="comma-separated file stems to run (default: all)")
    parser.add_argument("--methods", default=",".join(METHODS),
                        help=f"comma-separated: {', '.join(METHODS)}")
    parser.add_argument("--levels", default=",".join(f"{lv:g}" for lv in LEVELS),
                        help="comma-separated fractions of the surface kept")
    parser.add_argument("--hard", action="store_true",
                        help="the harder conditions instead of the levels: "
                             + ", ".join(HARD).replace("%", "%%"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--digits", type=int, default=6,
                        help="significant digits of the posed coordinates (0: no rounding)")
    parser.add_argument("--data", type=Path, default=DATA, help="the scan collection")
    parser.add_argument("--out", type=Path, default=None,
                        help="where the table goes (default: benchmarks/results/real_scans.md, "
                             "or real_scans_quick.md with --quick)")
    parser.add_argument("--title", default="", help="a line saying what code was measured")
    args = parser.parse_args(argv)

    names = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in names if m not in METHODS]
    if unknown:
        parser.error(f"unknown methods: {', '.join(unknown)} (known: {', '.join(METHODS)})")
    try:
        levels = tuple(float(x) for x in args.levels.split(",") if x.strip())
    except ValueError:
        parser.error("--levels takes numbers, e.g. 1,0.5,0.25")
    if not levels or not all(0 < lv <= 1 for lv in levels):
        parser.error("each level must lie in (0, 1]")
    records, regression = load_index(args.data)
    wanted = [s.strip() for s in args.scans.split(",") if s.strip()] or (
        list(QUICK_SCANS) if args.quick else [])
    if wanted:
        missing = sorted(set(wanted) - {Path(r["file"]).stem for r in records})
        if missing:
            parser.error(f"no such scans: {', '.join(missing)}")
    if args.hard:
        levels = HARD
    out = args.out or ROOT / "benchmarks" / "results" / (
        ("real_scans_hard" if args.hard else "real_scans") + ("_quick" if args.quick else "")
        + ".md")

    start = time.perf_counter()
    cases = run(records, names, levels, args.seed, args.data, args.digits,
                () if args.hard or wanted else regression, only=set(wanted))
    wall = time.perf_counter() - start
    rows = summary(cases, names, levels)
    text = table(rows)
    print(text)
    records = [r for r in records if not wanted or Path(r["file"]).stem in wanted]
    kinds = sorted({r["kind"] for r in records})
    body = (
        "# Axis accuracy on real scans\n\n"
        + (f"{args.title}\n\n" if args.title else "")
        + f"Machine: {machine()}. Command: `{command('real_scans.py', argv)}`. "
        f"Wall time {wall / 60:.1f} min.\n\n"
        f"{len(records)} public real scans of ceramic vessels ({', '.join(kinds)}; "
        f"{sum(r['handle'] for r in records)} with a handle; "
        f"{min(r['vertices'] for r in records)}-{max(r['vertices'] for r in records)} vertices; "
        "provenance and reference axes in benchmarks/data/real/README.md). Each is cut as in "
        "the synthetic benchmark (below 100 %: a random cube, then one chunk broken out), "
        "posed at random and "
        + (f"rounded to {args.digits} significant digits. " if args.digits > 0 else
           "not rounded. ")
        + (HARD_TEXT if args.hard else "")
        + "Rows 'as given': the scans kept exactly as reported (the flower pot of issue 8), "
        "without cut, pose or rounding. Success: angle < "
        f"{SUCCESS_ANGLE:g} deg and offset < {100 * SUCCESS_OFFSET:g} % of the diagonal. "
        "A case without an axis counts as 90 deg and infinite offset in the medians. "
        "NaN refusal: the method raised a ValueError about non-finite values on a valid "
        "scan.\n\n"
        f"{text}\n\n## Cases that did not succeed\n\n{failures(cases)}\n")
    write_result(out, body)


if __name__ == "__main__":
    main()
