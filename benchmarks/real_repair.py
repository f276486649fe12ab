"""Repair of real scans broken as pots break, scored with the paper's measure (eq. 6).

Every scan of benchmarks/data/real/ (public scans of real ceramic vessels,
provenance and reference axes in the README there) is broken in the ways a
pot breaks, each case seeded:

- "chunk": a rough chunk knocked out through the wall
  (`devtools.synthetic.break_pot`, as `benchmarks/real_scans.py` cuts),
  the break left open as in a scan of the surface alone;
- "rim": a band lost all the way round at the top (`break_band`), nothing
  of it left;
- "rim + lip sherd": a deeper band lost at the top with a quarter of the lip
  left in place, as a restorer would position a rim sherd;
- "fractured": where the scan, cleaned as the repair cleans it
  (`core.validate.validate_mesh`), is a closed solid, a fragment subtracted
  by an exact boolean (`fracture_pot`), leaving a closed broken solid with
  its break faces, as a real broken pot is scanned;
- "fractured worn": the same fracture with its break edges then worn round
  (`wear_breaks`), as an old sherd's are: no crease tells the break. The wear
  goes by edge rings, which on these coarse scans (edges longer than the wall
  is thick) moves vertices by several wall thicknesses;
- "fractured worn, 0.4 wall": the same wear with no vertex moved more than
  0.4 of the wall's thickness (`solid_thickness`), about as deep as the
  worn generated pots of `completion.py` are worn (0.34-0.49 of their wall).

The axis and support are those `core.detect.detect_axis` finds on the
broken scan, as a restorer would run it; the repair then runs in every mode
(auto, rotate, revolve) with the stitched output of the command line's
``--out`` (``stitch="auto"``) and, in auto mode, the missing piece. Each is
scored against the intact scan exactly as `benchmarks/completion.py` scores
(its `score_repairs`): E = vol(O n C) / vol(O u C) on stratified points.

Run from the repository root::

    python benchmarks/real_repair.py                 # 10 scans of every kind, about 15 min
    python benchmarks/real_repair.py --scans all     # all 40 scans, about an hour
    python benchmarks/real_repair.py --scans urn_natural,saucer_brown --damage chunk rim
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
from benchmarks.completion import (  # noqa: E402
    SWITCH,
    cell,
    copy_options,
    median,
    score_repairs,
    won_back,
)
from benchmarks.real_scans import DATA, load_index, load_scan  # noqa: E402
from core.completion import CompletionReference  # noqa: E402
from core.piece import solid_thickness  # noqa: E402
from core.repair import MODES  # noqa: E402
from core.stitch import is_closed_manifold  # noqa: E402
from core.validate import validate_mesh  # noqa: E402
from devtools.synthetic import (  # noqa: E402
    Pot,
    break_band,
    break_pot,
    fracture_pot,
    wear_breaks,
)

# How deep the bounded wear goes, as a share of the wall's thickness.
WEAR_DEPTH = 0.4

# name: (description, damage(scan, seed) -> broken scan). Heights are fractions of the
# scan's height along its reference axis, which points from the foot to the rim on
# every scan of the collection (checked in `rim_is_up`).
DAMAGE = {
    "chunk": ("1 chunk x 0.15 of the diagonal knocked out, open",
              lambda scan, seed: break_pot(scan, 1, 0.15, rng=seed)),
    "rim": ("band 0.8-1 lost all round, nothing left",
            lambda scan, seed: break_band(scan, 0.8, 1.05, rng=seed)),
    "rim + lip sherd": ("band 0.65-1 lost all round, 1/4 of the lip left",
                        lambda scan, seed: break_band(scan, 0.65, 1.05, fragment=0.25,
                                                      rng=seed)),
    "fractured": ("closed scans: 1 fragment x 0.12 subtracted exactly",
                  lambda scan, seed: fracture_pot(scan, 1, 0.12, rng=seed)),
    # Last, so that the other damages keep their seeds.
    "fractured worn": ("closed scans: as fractured, the break edges then worn round",
                       lambda scan, seed: wear_breaks(fracture_pot(scan, 1, 0.12, rng=seed))),
    "fractured worn, 0.4 wall": (
        "closed scans: as fractured worn, no vertex moved more than 0.4 of the wall",
        lambda scan, seed: wear_breaks(fracture_pot(scan, 1, 0.12, rng=seed),
                                       depth=WEAR_DEPTH * solid_thickness(scan.V, scan.F))),
}

# The default subset: every kind of vessel, closed and not (see the README of the data).
DEFAULT_SCANS = ("container_sb9", "pot_cabana", "mug_classic_blue", "pitcher_white",
                 "saucer_brown", "salad_plate_turquoise", "serving_bowl_white", "urn_natural",
                 "cup_b4_sand", "ramekin_white")


def rim_is_up(scan):
    """True if the scan's axis points from its foot to its rim.

    At the rim end the vessel is open: no surface near the axis within the
    last 3 % of the height; at the foot the floor crosses it. Where both ends
    reach the axis (a lidded teapot) or neither does, the axis is taken as
    it is.
    """
    d = scan.V - scan.axis.point
    h = d @ scan.axis.direction
    r = np.linalg.norm(d - np.outer(h, scan.axis.direction), axis=1)
    span = float(np.ptp(h))
    top = r[h > h.max() - 0.03 * span].min()
    bottom = r[h < h.min() + 0.03 * span].min()
    return not (bottom > top and top < 0.1 * np.ptp(r))


def run(records, damages, seed, n_points, progress=print, profile_options=None,
        copy_options=None):
    """Every (scan, damage) case; returns one row (a dict) per case and the skipped cases."""
    rows, skipped = [], []
    # Seeds from a scan's place in the whole collection: the same case whichever scans run.
    place = {r["file"]: i for i, r in enumerate(load_index()[0])}
    for record in records:
        si = place[record["file"]]
        scan = load_scan(record)
        closed = is_closed_manifold(scan.F)
        # Fractured from the scan as the repair cleans it (which drops the fin some
        # scans carry): closed solids only.
        clean = validate_mesh(scan.V, scan.F)
        solid = Pot(V=clean.V, F=clean.F, axis=scan.axis,
                    handle=np.zeros(len(clean.V), dtype=bool), name=scan.name)
        reference = None
        for damage in damages:
            # The same case whichever damages run with it.
            case_seed = 1000 * seed + 10 * si + list(DAMAGE).index(damage) + 1
            fractured = damage.startswith("fractured")
            if fractured and not is_closed_manifold(solid.F):
                skipped.append((record["file"], damage, "the scan is not a closed solid"))
                continue
            try:
                broken = DAMAGE[damage][1](solid if fractured else scan, case_seed)
            except ValueError as err:  # the damage left nothing usable: say so, count nothing
                skipped.append((record["file"], damage, str(err).splitlines()[0]))
                continue
            if reference is None:
                reference = CompletionReference(scan.V, scan.F, n_points=n_points, rng=seed)
            start = time.process_time()
            row = score_repairs(reference, broken, case_seed, profile_options=profile_options,
                                copy_options=copy_options)
            row.update(scan=record["file"], kind=record["kind"], damage=damage,
                       scan_closed=closed, cpu_seconds=time.process_time() - start)
            rows.append(row)
            progress(f"{record['file']:28s} {damage:16s} {len(broken.V):5d} v  "
                     f"E input {row['e_input']:.3f}  "
                     + "  ".join(f"{m} {row[f'e_{m}']:.3f}/{row[f'e_stitched_{m}']:.3f}"
                                 for m in MODES)
                     + "".join(f"  {m} FAILED: {row[f'error_{m}']}" for m in MODES
                               if f"error_{m}" in row)
                     + (f"  detection FAILED: {row['error_detect']}"
                        if "error_detect" in row else ""))
    return rows, skipped


def _below(rows, key):
    return "/".join(str(sum(r[f"{key}_{m}"] < r["e_input"] for r in rows)) for m in MODES)


def table(rows, damages):
    """Markdown table lines, one row per damage."""
    slash = "/".join(MODES)
    header = (["damage", "cases", "vertices", "no axis", f"repair failures ({slash})",
               "E input"] + [f"E {m}" for m in MODES] + [f"E stitched {m}" for m in MODES]
              + [f"won back {m}" for m in MODES] + [f"worst won back {m}" for m in MODES]
              + [f"below input ({slash})", f"stitched below input ({slash})",
                 f"stitched ({slash})",
                 f"stitched watertight, where the input was closed ({slash})"]
              + [f"s {m}" for m in MODES] + ["CPU s per case"])
    body = []
    for damage in damages:
        sel = [r for r in rows if r["damage"] == damage]
        if not sel:
            continue
        back = {m: [won_back(r[f"e_{m}"], r["e_input"]) for r in sel] for m in MODES}
        closed = [r for r in sel if r["input_closed"]]
        cells = [f"{damage} ({DAMAGE[damage][0]})", len(sel),
                 f"{median([r['vertices'] for r in sel]):.0f}",
                 sum(bool(r.get("no_axis")) for r in sel),
                 "/".join(str(sum(f"error_{m}" in r for r in sel)) for m in MODES),
                 f"{median([r['e_input'] for r in sel]):.3f}"]
        cells += [f"{median([r[f'e_{m}'] for r in sel]):.3f}" for m in MODES]
        cells += [f"{median([r[f'e_stitched_{m}'] for r in sel]):.3f}" for m in MODES]
        cells += [cell(median(back[m]), ".2f") for m in MODES]
        cells += [cell(min((b for b in back[m] if np.isfinite(b)), default=float("nan")), ".2f")
                  for m in MODES]
        cells += [_below(sel, "e"), _below(sel, "e_stitched"),
                  "/".join(str(sum(bool(r.get(f"stitched_{m}")) for r in sel)) for m in MODES)
                  + f" of {len(sel)}",
                  ("/".join(str(sum(bool(r[f"watertight_{m}"]) for r in closed)) for m in MODES)
                   + f" of {len(closed)}") if closed else "n/a"]
        for m in MODES:
            t = [r[f"t_{m}"] for r in sel if np.isfinite(r[f"t_{m}"]) and not r.get("no_axis")]
            cells.append(f"{median(t):.1f} (max {max(t, default=float('nan')):.1f})")
        cells.append(f"{median([r['cpu_seconds'] for r in sel]):.1f}")
        body.append(cells)
    return markdown_table(header, body)


def findings(rows, skipped):
    """Lines naming every failure, every score below its input and every case not run."""
    lines = ["## Repair failures", ""]
    failed = [(r, m) for r in rows for m in ("detect", *MODES) if f"error_{m}" in r]
    lines += [f"- {r['scan']}, {r['damage']}, {m}: {r[f'error_{m}']}" for r, m in failed] or \
        ["None."]
    lines += ["", "## Below the input", ""]
    below = [(r, m, key) for r in rows for m in MODES for key in ("e", "e_stitched")
             if r[f"{key}_{m}"] < r["e_input"]]
    lines += [f"- {r['scan']}, {r['damage']}, {m}"
              f"{' stitched' if key == 'e_stitched' else ''}: E {r[f'{key}_{m}']:.4f} "
              f"against {r['e_input']:.4f} for the input" for r, m, key in below] or ["None."]
    lines += ["", "## No axis found on the broken scan", ""]
    lines += [f"- {r['scan']}, {r['damage']}" for r in rows if r.get("no_axis")] or ["None."]
    lines += ["", "## Not stitched (stitch=\"auto\")", ""]
    reasons = {}
    for r in rows:
        for m in MODES:
            why = r.get(f"why_not_stitched_{m}")
            if why:
                reasons.setdefault(why.split(":")[1].split(",")[0].strip() if ":" in why
                                   else why, []).append(f"{r['scan']} {r['damage']} {m}")
    lines += [f"- {len(cases)} repairs: {why} (e.g. {cases[0]})"
              for why, cases in reasons.items()] or ["None."]
    lines += ["", "## Cases not run", ""]
    lines += [f"- {scan}, {damage}: {why}" for scan, damage, why in skipped] or ["None."]
    return lines


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scans", default=",".join(DEFAULT_SCANS),
                        help="comma-separated file stems to run, or 'all' (default: "
                             f"{len(DEFAULT_SCANS)} scans of every kind)")
    parser.add_argument("--damage", nargs="*", choices=list(DAMAGE), default=list(DAMAGE))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--points", type=int, default=200_000,
                        help="stratified points for the completion measure")
    parser.add_argument("--fit-to-surface", choices=list(SWITCH), default="default",
                        help="fit_to_surface for auto and revolve (default: their defaults)")
    parser.add_argument("--blend-outliers", choices=list(SWITCH), default="default",
                        help="the copies' outlier test for auto and rotate (on: the default "
                             "outlier_factor, off: None; default: their defaults)")
    parser.add_argument("--rows-json", type=Path, default=None,
                        help="also save the per-case rows here")
    parser.add_argument("--from-json", type=Path, nargs="*", default=None,
                        help="make the table from saved rows instead of running")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" /
                        "real_repair.md")
    args = parser.parse_args(argv)

    records, _ = load_index(DATA)
    wanted = [s.strip() for s in args.scans.split(",") if s.strip()]
    if wanted and wanted != ["all"]:
        missing = sorted(set(wanted) - {Path(r["file"]).stem for r in records})
        if missing:
            parser.error(f"no such scans: {', '.join(missing)}")
        records = [r for r in records if Path(r["file"]).stem in wanted]
    upside_down = [r["file"] for r in records if not rim_is_up(load_scan(r))]
    start = time.perf_counter()
    if args.from_json:
        saved = [json.loads(path.read_text()) for path in args.from_json]
        rows = [row for doc in saved for row in doc["rows"]]
        skipped = [tuple(s) for doc in saved for s in doc["skipped"]]
    else:
        fit = SWITCH[args.fit_to_surface]
        rows, skipped = run(records, args.damage, args.seed, args.points,
                            profile_options=None if fit is None else {"fit_to_surface": fit},
                            copy_options=copy_options(args.blend_outliers))
        if args.rows_json is not None:
            args.rows_json.write_text(json.dumps({"rows": rows, "skipped": skipped}, indent=1))
    wall = time.perf_counter() - start
    lines = table(rows, args.damage)
    print("\n".join(lines))
    n_closed = sum(is_closed_manifold(load_scan(r).F) for r in records)
    text = "\n".join([
        "# Repair of broken real scans (paper, eq. 6)",
        "",
        f"Machine: {machine()}. Command: `{command('real_repair.py', argv)}`. "
        f"Wall time {wall / 60:.1f} min.",
        "",
        f"{len(records)} public real scans (benchmarks/data/real/), {n_closed} of them closed "
        "solids as published; each broken per damage below with a seeded break, its axis and "
        "support detected on the broken scan, repaired in every mode (stitch=\"auto\", the "
        "missing piece in auto mode) and scored against the intact scan as "
        "`benchmarks/completion.py` scores (`score_repairs`), E from "
        f"{args.points} stratified points. Won back = (E_repair - E_input) / (1 - E_input), "
        "worst = the lowest in the row; 'stitched' counts repairs whose stitched mesh was "
        "made (the others score their input with the fill beside it); a case with no axis "
        "scores its input in every mode and is left out of the seconds. Scans whose axis "
        "does not point to the rim: " + (", ".join(upside_down) or "none") + ".",
        "",
        *lines,
        "",
        *findings(rows, skipped),
        "",
    ])
    write_result(args.out, text)


if __name__ == "__main__":
    main()
