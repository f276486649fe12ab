"""Completion of broken pots by every repair mode, with the paper's measure (eq. 6).

Intact solid pots from `devtools.synthetic` (vase, bowl, bottle, jar; without
and with a handle; irregular triangulation, about 50k vertices) are damaged
in two ways: chunks knocked out (`break_pot`, three levels) and the damage
of issue 11, made by other breaking processes: a band lost all the way round
(`break_band`: a neck with a lip sherd left or nothing left, a base with a foot
sherd left or nothing below) and several sherds lost (`shatter_pot`). All these
leave the break open, as a scan of the surface alone would; the "fractured"
rows are closed broken pots, as real broken pots are scanned with their break
faces (`fracture_pot`: fragments subtracted by an exact boolean; "fractured worn"
with the break edges worn round, as on an old sherd, by `wear_breaks`). Each broken
pot is repaired about the axis and support that `core.detect.detect_axis`
finds on it, as a restorer would run it (`--axis true` uses the true ones),
in every mode of `core.repair`, stitched as the command line's `--out` is
(``stitch="auto"``). The table gives per damage and handle group the median
E = vol(O ∩ C) / vol(O ∪ C) of the input and of each mode (on the repaired
mesh, the input plus its fill, and on the stitched one), the median and the
worst share of the missing volume won back, (E_repair - E_input) /
(1 - E_input), how many repairs scored below their input, how many stitched
outputs are watertight where the input was closed (and, for open inputs, how
many the bridging closed), the seconds per repair (without detection) and of
its stitching, and the missing piece made from the auto repair (watertight
count, IoU with the part knocked out).

Run from the repository root::

    python benchmarks/completion.py
    python benchmarks/completion.py --damage "fractured small" "fractured severe" \
        "fractured worn" --points 100000 \
        --rows-json benchmarks/results/completion_rows_closed.json \
        --out benchmarks/results/completion_closed.md
    python benchmarks/completion.py --base-heights 0.05 0.1 0.2 --complete-base on \
        --out benchmarks/results/completion_base_on.md

`--base-heights` runs "base H" rows (a band from below the base up to H of the
height lost, nothing below); `--complete-base on/off` and `--fit-to-surface
on/off` set those options of auto and revolve, `--blend-outliers on/off` the
copies' outlier test (`outlier_factor`) of auto and rotate; `--imperfection A` makes the pots
hand-made (an oval section and a wobble of A times the radius, as
`devtools.synthetic.make_pot` makes them).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.completion import CompletionReference, occupancy  # noqa: E402
from core.meshutil import is_watertight  # noqa: E402
from core.repair import MODES, Repairer  # noqa: E402
from core.repair_settings import BLEND_OUTLIER_FACTOR  # noqa: E402
from core.stitch import is_closed_manifold  # noqa: E402
from devtools.synthetic import (  # noqa: E402
    KINDS,
    break_band,
    break_pot,
    fracture_pot,
    make_pot,
    shatter_pot,
    wear_breaks,
)

# name: (description, damage(pot, seed) -> broken pot)
DAMAGE = {
    "small": ("chunks 1 x 0.12", lambda pot, seed: break_pot(pot, 1, 0.12, rng=seed)),
    "medium": ("chunks 2 x 0.18", lambda pot, seed: break_pot(pot, 2, 0.18, rng=seed)),
    "severe": ("chunks 3 x 0.22", lambda pot, seed: break_pot(pot, 3, 0.22, rng=seed)),
    "shattered": ("5 of 24 sherds lost", lambda pot, seed: shatter_pot(pot, 24, 5, rng=seed)),
    "neck + lip sherd": ("band 0.62-1 lost, 1/4 of the lip left",
                         lambda pot, seed: break_band(pot, 0.62, 1.05, fragment=0.25,
                                                      rng=seed)),
    "neck": ("band 0.62-1 lost, nothing left",
             lambda pot, seed: break_band(pot, 0.62, 1.05, rng=seed)),
    "base + foot sherd": ("band 0-0.18 lost, 0.3 of the foot left",
                          lambda pot, seed: break_band(pot, -0.01, 0.18, fragment=0.3,
                                                       rng=seed)),
    "base": ("band 0-0.15 lost, nothing below",
             lambda pot, seed: break_band(pot, -0.06, 0.15, rng=seed)),
    "fractured small": ("closed, 1 fragment x 0.12 lost",
                        lambda pot, seed: fracture_pot(pot, 1, 0.12, rng=seed)),
    "fractured severe": ("closed, 3 fragments x 0.18 lost",
                         lambda pot, seed: fracture_pot(pot, 3, 0.18, rng=seed)),
    "fractured worn": ("closed, 3 fragments x 0.18 lost, break edges worn round",
                       lambda pot, seed: wear_breaks(fracture_pot(pot, 3, 0.18, rng=seed))),
}
BAND_ROWS = ["neck + lip sherd", "neck", "base + foot sherd", "base"]
# Band rows with nothing left beyond the band: no surface shows where the vessel ended.
NOTHING_LEFT_ROWS = ["neck", "base"]
# Modes whose settings have `complete_base` and `fit_to_surface` (rotate has no profile).
PROFILE_MODES = ("auto", "revolve")
# Modes that blend rotated copies, whose settings have `outlier_factor`.
COPY_MODES = ("auto", "rotate")
# The command-line choices of those options: "default" leaves the mode's default.
SWITCH = {"default": None, "on": True, "off": False}


def copy_options(blend_outliers):
    """The copy modes' options for a `--blend-outliers` choice (on: the default factor)."""
    switch = SWITCH[blend_outliers]
    if switch is None:
        return {}
    return {"outlier_factor": BLEND_OUTLIER_FACTOR if switch else None}


def add_base_rows(heights):
    """Add a "base H" damage row per height: the band from below the base to H lost."""
    names = []
    for height in heights:
        name = f"base {height:g}"
        DAMAGE[name] = (f"band 0-{height:g} lost, nothing below",
                        lambda pot, seed, h=height: break_band(pot, -0.06, h, rng=seed))
        BAND_ROWS.append(name)
        NOTHING_LEFT_ROWS.append(name)
        names.append(name)
    return names


def support_of(pot):
    from core.support import symmetric_support

    return symmetric_support(pot.V, pot.axis, F=pot.F).mask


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


def run_case(pot, level, seed, n_points, detect=True, profile_options=None, copy_options=None):
    broken = DAMAGE[level][1](pot, seed)
    reference = CompletionReference(pot.V, pot.F, n_points=n_points, rng=seed)
    return score_repairs(reference, broken, seed, detect, profile_options, copy_options)


def _failure(err):
    """One line for a failed stage: the error's type, first line and where it was raised."""
    where = traceback.extract_tb(err.__traceback__)[-1]
    lines = str(err).splitlines()
    return (f"{type(err).__name__}: {lines[0] if lines else ''} "
            f"({Path(where.filename).name}:{where.lineno})")


def score_repairs(reference, broken, seed, detect=True, profile_options=None,
                  copy_options=None):
    """Repair `broken` in every mode and score each against the intact `reference` (eq. 6).

    Parameters
    ----------
    reference : CompletionReference
        Occupancy of the intact pot.
    broken : Pot
        The damaged pot (its `axis` is the true one, used with ``detect=False``
        and to measure the detected axis's error).
    seed : int
        Seed of the detection and of every repair.
    detect : bool
        Repair about the axis and support `detect_axis` finds on `broken`
        (True), or about the true axis and its symmetric support.
    profile_options : dict, optional
        Options of the modes with a profile (``complete_base``,
        ``fit_to_surface``); the others keep their defaults.
    copy_options : dict, optional
        Options of the modes with rotated copies (``outlier_factor``).

    Returns
    -------
    dict
        The row: ``e_input``, per mode ``e_<mode>``, ``e_stitched_<mode>``,
        ``watertight_<mode>``, ``stitched_<mode>``, ``t_<mode>``,
        ``t_stitch_<mode>``, ``error_<mode>`` (a failed repair: it then
        scores its input), and the auto repair's missing piece.
    """
    row = {"vertices": len(broken.V), "e_input": reference.score(broken.V, broken.F),
           "input_closed": is_closed_manifold(broken.F)}
    if detect:
        try:
            axis, mask = detected_axis(broken, seed)
        except Exception as err:  # a failing detection is a result, not a crash
            row["error_detect"] = _failure(err)
            axis = None
        if axis is None:
            # No axis: nothing is repaired, so each mode scores what the input scores.
            row.update({f"e_{m}": row["e_input"] for m in MODES})
            row.update({f"e_stitched_{m}": row["e_input"] for m in MODES})
            row.update({f"watertight_{m}": row["input_closed"] for m in MODES})
            row.update({f"t_{m}": 0.0 for m in MODES}, t_piece=0.0, piece_ok=False,
                       piece_iou=0.0, no_axis=True)
            return row
        row["axis_error"] = axis.angle_to(broken.axis)
    else:
        axis, mask = broken.axis, support_of(broken)
    try:
        repairer = Repairer(broken.V, broken.F, axis, mask)
    except Exception as err:
        repairer, refused = None, _failure(err)
    for mode in MODES:
        options = {**(profile_options or {} if mode in PROFILE_MODES else {}),
                   **(copy_options or {} if mode in COPY_MODES else {})}
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            if repairer is None:
                raise ValueError(refused)
            result = repairer.run(mode=mode, rng=seed, want_piece=mode == "auto", stitch="auto",
                                  **options)
            t_repair, c_repair = time.perf_counter() - t0, time.process_time() - c0
            # Scored inside: a repair with non-finite output fails here, as a repair failure.
            e_repair = reference.score(*result.repaired)
            stitched = result.stitched or result.repaired
            e_stitched = reference.score(*stitched)
        except Exception as err:  # a failing repair is a result, not a crash of the benchmark
            row[f"error_{mode}"] = _failure(err)
            row[f"e_{mode}"], row[f"t_{mode}"] = row["e_input"], float("nan")
            row[f"e_stitched_{mode}"], row[f"watertight_{mode}"] = row["e_input"], False
            continue
        row[f"t_{mode}"], row[f"e_{mode}"], row[f"e_stitched_{mode}"] = \
            t_repair, e_repair, e_stitched
        row[f"cpu_{mode}"] = c_repair
        row[f"stitched_{mode}"] = result.stitched is not None
        row[f"watertight_{mode}"] = is_closed_manifold(stitched[1])
        row[f"t_stitch_{mode}"] = result.timings.get("stitch", float("nan"))
        if result.stitched is None:
            row[f"why_not_stitched_{mode}"] = next(
                (n for n in result.notes if n.startswith("not stitched")), "")
        if mode == "auto":
            # Stitched, the piece is made with the stitching (in its seconds).
            row["t_piece"] = result.timings.get("piece", float("nan"))
            PV, PF = result.piece
            row["piece_ok"] = len(PF) > 0 and is_watertight(PF)
            # How well the piece matches what was knocked out: intact minus broken.
            missing = reference.inside & ~occupancy(broken.V, broken.F, reference.points)
            piece = occupancy(PV, PF, reference.points)
            row["piece_iou"] = float((missing & piece).sum() / max((missing | piece).sum(), 1))
    return row


def _counts(rows, key, where):
    """'k/n' per mode (auto/rotate/revolve): rows with `key` true among those `where` holds."""
    chosen = [r for r in rows if where(r) and f"{key}_{MODES[0]}" in r]
    if not chosen:
        return "n/a"
    return "/".join(str(sum(bool(r.get(f"{key}_{m}")) for r in chosen)) for m in MODES) + \
        f" of {len(chosen)}"


def table(results):
    """Markdown table lines, one row per damage and handle group."""
    slash = "/".join(MODES)
    columns = (["damage", "handles", "pots", "vertices", "E input"]
               + [f"E {m}" for m in MODES]
               + [f"E stitched {m}" for m in MODES]
               + [f"won back {m}" for m in MODES]
               + [f"worst won back {m}" for m in MODES]
               + [f"below input ({slash})", f"stitched below input ({slash})",
                  f"stitched watertight, where the input was closed ({slash})",
                  f"open input closed by bridging ({slash})"]
               + [f"s {m}" for m in MODES]
               + [f"CPU s {m}" for m in MODES]
               + [f"s stitch ({slash})", "s piece", "watertight pieces", "piece IoU"])
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for (level, handles), rows in results.items():
        e_in = [r["e_input"] for r in rows]
        back = {m: [won_back(r[f"e_{m}"], r["e_input"]) for r in rows] for m in MODES}
        below = {m: sum(r[f"e_{m}"] < r["e_input"] for r in rows) for m in MODES}
        cells = [f"{level} ({DAMAGE[level][0]})", str(handles), str(len(rows)),
                 f"{median([r['vertices'] for r in rows]):.0f}", f"{median(e_in):.3f}"]
        cells += [f"{median([r[f'e_{m}'] for r in rows]):.3f}" for m in MODES]
        cells += [cell(median([r.get(f"e_stitched_{m}") for r in rows]), ".3f") for m in MODES]
        cells += [cell(median(back[m]), ".2f") for m in MODES]
        cells += [cell(min((b for b in back[m] if np.isfinite(b)), default=float("nan")), ".2f")
                  for m in MODES]
        cells.append("/".join(str(below[m]) for m in MODES))
        stitched = [r for r in rows if f"e_stitched_{MODES[0]}" in r]
        cells.append("/".join(str(sum(r[f"e_stitched_{m}"] < r["e_input"] for r in stitched))
                              for m in MODES) if stitched else "n/a")
        cells.append(_counts(rows, "watertight", lambda r: r.get("input_closed")))
        cells.append(_counts(rows, "watertight", lambda r: r.get("input_closed") is False))
        for m in MODES:
            t = [r[f"t_{m}"] for r in rows if np.isfinite(r[f"t_{m}"])]
            cells.append(f"{median(t):.1f} (max {max(t, default=float('nan')):.1f})")
        for m in MODES:
            # Rows written before the CPU column have none.
            c = [r[f"cpu_{m}"] for r in rows if np.isfinite(r.get(f"cpu_{m}", np.nan))]
            cells.append(f"{median(c):.1f} (max {max(c):.1f})" if c else "n/a")
        cells.append("/".join(cell(median([r.get(f"t_stitch_{m}") for r in rows]), ".1f")
                              for m in MODES))
        cells += [cell(median([r.get("t_piece") for r in rows]), ".1f"),
                  f"{sum(bool(r.get('piece_ok')) for r in rows)}/{len(rows)}",
                  cell(median([r.get("piece_iou") for r in rows]), ".2f")]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--vertices", type=int, default=50_000)
    parser.add_argument("--points", type=int, default=400_000,
                        help="stratified points for the completion measure")
    parser.add_argument("--seeds", type=int, default=1, help="pots per kind and handle group")
    parser.add_argument("--axis", choices=("detected", "true"), default="detected",
                        help="repair about the axis and support that detect_axis finds on the "
                             "broken pot (as a restorer would), or about the true ones")
    parser.add_argument("--damage", nargs="*", default=None,
                        help=f"rows to run (default: all of {', '.join(DAMAGE)}; only the "
                             "base rows when --base-heights is given)")
    parser.add_argument("--base-heights", type=float, nargs="*", default=[],
                        help="run a 'base H' row per height H: a band from below the base "
                             "up to H of the height lost, nothing below")
    parser.add_argument("--complete-base", choices=list(SWITCH), default="default",
                        help="complete_base for auto and revolve (default: their defaults)")
    parser.add_argument("--fit-to-surface", choices=list(SWITCH), default="default",
                        help="fit_to_surface for auto and revolve (default: their defaults)")
    parser.add_argument("--blend-outliers", choices=list(SWITCH), default="default",
                        help=f"the copies' outlier test for auto and rotate (on: "
                             f"outlier_factor={BLEND_OUTLIER_FACTOR:g}, off: None; default: "
                             "their defaults)")
    parser.add_argument("--imperfection", type=float, default=0.0,
                        help="hand-made pots: oval and wobble of this fraction of the radius")
    parser.add_argument("--kinds", nargs="*", choices=KINDS, default=list(KINDS))
    parser.add_argument("--handles", type=int, nargs="*", default=[0, 1],
                        help="handle groups to run (default: 0 and 1)")
    parser.add_argument("--rows-json", type=Path, default=None,
                        help="also save the per-pot rows here (to make one table of runs split "
                             "over several processes with --from-json)")
    parser.add_argument("--from-json", type=Path, nargs="*", default=None,
                        help="make the table from saved rows instead of running")
    parser.add_argument("--out", type=Path, default=None,
                        help="default: benchmarks/results/completion.md, or "
                             "completion_true_axis.md with --axis true (completion_base*.md "
                             "with --base-heights)")
    args = parser.parse_args()
    base_rows = add_base_rows(args.base_heights)
    if args.damage is None:
        args.damage = base_rows or list(DAMAGE)
    unknown = sorted(set(args.damage) - set(DAMAGE))
    if unknown:
        parser.error(f"unknown damage row(s): {', '.join(unknown)}")
    profile_options = {name: SWITCH[value] for name, value in
                       (("complete_base", args.complete_base),
                        ("fit_to_surface", args.fit_to_surface)) if SWITCH[value] is not None}
    detect = args.axis == "detected"
    if args.out is None:
        name = "completion.md" if detect else "completion_true_axis.md"
        if base_rows:
            name = name.replace("completion", "completion_base")
        args.out = ROOT / "benchmarks" / "results" / name

    results = {}
    if args.from_json:
        saved = [row for path in args.from_json for row in json.loads(path.read_text())]
        add_base_rows(sorted({float(r["level"].split()[1]) for r in saved
                              if r["level"] not in DAMAGE and r["level"].startswith("base ")}))
        for handles in sorted({r["handles"] for r in saved}):
            for level in DAMAGE:
                rows = [r for r in saved if r["handles"] == handles and r["level"] == level]
                if rows:
                    results[(level, handles)] = rows
    else:
        for handles in args.handles:
            for level in args.damage:
                results[(level, handles)] = []
        for handles in args.handles:
            for kind in args.kinds:
                for seed in range(args.seeds):
                    pot = make_pot(kind, rng=100 * handles + seed, n_vertices=args.vertices,
                                   handles=handles, imperfection=args.imperfection)
                    for level in args.damage:
                        row = run_case(pot, level, seed + 1, args.points, detect,
                                       profile_options, copy_options(args.blend_outliers))
                        row.update(kind=kind, handles=handles, level=level)
                        results[(level, handles)].append(row)
                        print(f"{kind:6s} handles={handles} {level:18s} "
                              + " ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}"
                                         for k, v in row.items()), flush=True)
                        if args.rows_json is not None:
                            args.rows_json.write_text(json.dumps(
                                [r for rows in results.values() for r in rows], indent=1))

    lines = table(results)
    all_rows = [r for rows in results.values() for r in rows]
    below = {m: sum(r[f"e_{m}"] < r["e_input"] for r in all_rows) for m in MODES}
    errors = [r[f"error_{m}"] for r in all_rows for m in MODES if f"error_{m}" in r]
    axis_errors = [r["axis_error"] for r in all_rows if "axis_error" in r]
    no_axis = sum(bool(r.get("no_axis")) for r in all_rows)
    band = {left: [won_back(r["e_auto"], r["e_input"]) for (level, _), rows in results.items()
                   if level in BAND_ROWS and (level in NOTHING_LEFT_ROWS) != left for r in rows]
            for left in (True, False)}
    closed = [r for r in all_rows if r.get("input_closed") and f"watertight_{MODES[0]}" in r]
    watertight = {m: sum(bool(r[f"watertight_{m}"]) for r in closed) for m in MODES}
    machine = (f"{os.cpu_count()} cores ({platform.machine()}), Python "
               f"{platform.python_version()}, numpy {np.__version__}, shared with other jobs")
    command = "python benchmarks/completion.py " + " ".join(sys.argv[1:])
    text = "\n".join(
        [
            "# Completion of broken pots (paper, eq. 6)",
            "",
            f"Machine: {machine}. Command: `{command.strip()}`.",
            "",
            f"Pots: {', '.join(sorted({r['kind'] for rows in results.values() for r in rows}))}"
            f", {args.seeds} per kind and handle group, about "
            f"{args.vertices} vertices, irregular triangulation. Damage: chunks knocked out "
            "(`devtools.synthetic.break_pot`, fragments x radius as a fraction of the diagonal), "
            "sherds lost (`shatter_pot`) and bands lost all round (`break_band`, heights as "
            "fractions of the pot's height), all with the break left open; fractured: closed "
            "broken pots, fragments subtracted by an exact boolean (`fracture_pot`; worn: "
            "their break edges smoothed, `wear_breaks`). "
            + ("Axis and support: those `core.detect.detect_axis` finds on the broken pot "
               "(a pot with no axis found counts as not repaired). "
               if detect else "Axis: the true one; support: `core.support.symmetric_support`. ")
            + f"E from {args.points} stratified points, winding number occupancy, scoring "
            "each mode's `repaired` mesh (the input plus its checked fill) and, as E stitched, "
            "its stitched mesh (`stitch=\"auto\"`: exact boolean union for a closed input, "
            "the fill's border bridged to the break's for an open one). Medians per row; "
            "won back = (E_repair - E_input) / (1 - E_input), worst = the lowest in the row; "
            "seconds per repair (wall, and CPU of the repairing process: on a shared machine "
            "the wall time includes waiting for a core) exclude detection and include the "
            "stitching and its check (auto also its missing piece, 's piece'); the piece comes "
            "from the auto repair (IoU against the intact pot "
            "minus the broken one, on the same points).",
            "",
            *lines,
            "",
            "Repairs below their input: "
            + ", ".join(f"{m} {below[m]}" for m in MODES) + f" (of {len(all_rows)} each).",
            *([f"Auto on the band-loss rows with a sherd left beyond the band: median won "
               f"back {median(band[True]):.2f}."] if band[True] else []),
            *([f"Auto on the band-loss rows with nothing left beyond the band: median won "
               f"back {median(band[False]):.2f}."] if band[False] else []),
            *(["Stitched outputs watertight where the input was closed: "
               + ", ".join(f"{m} {watertight[m]}/{len(closed)}" for m in MODES) + "."]
              if closed else []),
            *([f"Detected axes: median error {median(axis_errors):.3f} deg, "
               f"largest {max(axis_errors, default=float('nan')):.3f} deg; "
               f"no axis found on {no_axis} of {len(all_rows)} pots."] if detect else []),
            f"Repair failures: {len(errors)}" + (f" (first: {errors[0]})" if errors else ""),
            "",
        ]
    )
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)


if __name__ == "__main__":
    main()
