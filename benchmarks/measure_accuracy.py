"""Accuracy of the measurements (`core.measure`) against the generating profile, with their +/-.

Generated vessels of every kind (`devtools.synthetic`, 100 mm tall), each:
intact; broken (two chunks knocked out); cut to 50 % of the surface by a
random cube; and a 25 % rim sherd (a quarter of the circumference from the
rim down to an irregular break below mid-height). Each is posed randomly,
given noise along the normals, its axis *detected* (`core.detect`), and
measured with the detected support.

The truth comes from the exact generating section (`synthetic.pot_section`)
read the same way as a measured profile (`measure.section_figures`, with
the true wall thickness; the widest point and the neck only where the piece
holds their height), and from the piece in its own, unposed frame
(present height, which parts it holds, and its rim and base EVE about the
true axis). A figure is compared where both the truth and the measurement
exist. Per condition and figure the table gives the number of comparisons,
the median and 90th-percentile error (percent of the true value; EVE in
percentage points), and how often the truth lies within the reported +/-.
Height is compared where the piece holds both rim and base (the whole
vessel's height).

Run from the repository root::

    python benchmarks/measure_accuracy.py --seeds 3
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import machine, write_result  # noqa: E402
from core.detect import detect_axis  # noqa: E402
from core.measure import measure, mesh_eve, section_figures  # noqa: E402
from core.orientation import rotation_onto_z  # noqa: E402
from devtools.synthetic import (  # noqa: E402
    KINDS,
    Pot,
    break_pot,
    cut_pot,
    make_pot,
    pot_section,
    random_pose,
)

CONDITIONS = ("intact", "broken", "cut 50 %", "rim sherd 25 %")
FIGURES = ("rim_diameter_outer", "rim_diameter_inner", "max_diameter", "base_diameter",
           "neck_diameter", "height", "wall_thickness_median", "capacity", "material_volume",
           "rim_eve", "base_eve")
WALL = 0.04
SCALE = 100.0  # the vessels are 100 mm tall
GOALS = {("rim_diameter_outer", "intact"): 1.0, ("rim_diameter_outer", "cut 50 %"): 1.0,
         ("rim_diameter_outer", "rim sherd 25 %"): 3.0, ("capacity", "intact"): 3.0,
         ("rim_eve", None): 5.0, ("base_eve", None): 5.0, ("height", None): 1.0}


def rim_sherd(pot, share, rng):
    """A rim sherd: `share` of the circumference, from the rim down to an irregular break."""
    C = pot.V[pot.F].mean(axis=1)
    theta = np.arctan2(C[:, 2], C[:, 0])
    centre = rng.uniform(-np.pi, np.pi)
    half = np.pi * share * (1 + 0.1 * np.sin(5 * C[:, 1] + rng.uniform(0, 6)))
    off = np.abs(np.angle(np.exp(1j * (theta - centre))))
    low = 0.5 + 0.08 * np.sin(3 * theta + rng.uniform(0, 6)) + 0.03 * np.sin(11 * theta)
    keep = (off < half) & (C[:, 1] > low)
    F = pot.F[keep]
    used, inverse = np.unique(F.ravel(), return_inverse=True)
    return Pot(V=pot.V[used], F=inverse.reshape(F.shape), axis=pot.axis,
               handle=pot.handle[used], name=f"{pot.name}, rim sherd {share:.2f}",
               source=pot.source[used])


def make_case(kind, condition, seed, vertices):
    """(intact pot, damaged piece in its own frame) for one case."""
    rng = np.random.default_rng([seed, CONDITIONS.index(condition)])
    intact = make_pot(kind, rng=seed, n_vertices=vertices, wall_thickness=WALL)
    if condition == "intact":
        piece = intact
    elif condition == "broken":
        piece = break_pot(intact, fragments=2, size=0.15, rng=rng)
    elif condition == "cut 50 %":
        piece = cut_pot(intact, 0.5, rng=rng)
    else:
        piece = rim_sherd(intact, 0.25, rng)
    return intact, piece


def truth_of(kind, seed, intact, piece):
    """The true figures (in mm and litres) of a piece of a generated pot."""
    section = pot_section(kind, rng=seed, wall_thickness=WALL)
    polygon = section * SCALE
    top = intact.V[:, 1].max()
    # The piece's parts, in the intact frame (height 1, base at 0, rim at the top).
    y = piece.V[:, 1]
    rim = bool(y.max() >= top - WALL / 2)  # some of the lip is left
    base_r = float(section[np.flatnonzero(section[:, 1] == 0)[-1], 0])
    floor = (y < WALL / 4) & (np.hypot(piece.V[:, 0], piece.V[:, 2]) < 0.9 * base_r)
    base = bool(floor.any())
    values, _, _ = section_figures(polygon, WALL * SCALE, rim=rim, base=base)
    # The widest point and the neck count only where the piece holds their height.
    for name in ("max_diameter", "neck_diameter"):
        at = values.pop(f"{name}_height", None)
        if at is not None and not y.min() * SCALE <= at <= y.max() * SCALE:
            values.pop(name)
    values["height"] = float(np.ptp(y)) * SCALE
    R = rotation_onto_z([0.0, 1.0, 0.0])
    U = piece.V @ R.T * SCALE
    U[:, 2] -= U[:, 2].min()
    values["rim_eve"], values["base_eve"] = mesh_eve(
        U, piece.F, (top - y.min()) * SCALE, 0.0, WALL * SCALE, rim=rim, base=base,
        base_radius=values.get("base_diameter", 0) / 2 or None)
    for name in ("capacity", "material_volume"):
        if name in values:
            values[name] *= 1e-6  # mm^3 to litres
    return values, rim, base


def run_case(kind, condition, seed, vertices, noise, refits):
    intact, piece = make_case(kind, condition, seed, vertices)
    truth, rim, base = truth_of(kind, seed, intact, piece)
    posed = random_pose(piece, rng=seed + 1000, scale=(SCALE, SCALE), noise=noise)
    t0 = time.perf_counter()
    found = detect_axis(posed.V, posed.F, rng=seed)
    if found.axis is None:
        return {"truth": truth, "measured": None, "seconds": time.perf_counter() - t0,
                "why": found.reason}
    result = measure(posed.V, posed.F, found.axis, found.support_mask, units="mm",
                     refits=refits, rng=seed)
    y = intact.V[posed.source, 1]
    up_ok = bool(np.corrcoef(y, posed.V @ result.orientation.up)[0, 1] > 0)
    return {"truth": truth, "measured": result, "rim": rim, "base": base, "up_ok": up_ok,
            "seconds": time.perf_counter() - t0, "angle": found.axis.angle_to(posed.axis)}


def error(name, measured, true):
    if name in ("rim_eve", "base_eve"):
        return 100.0 * abs(measured - true)
    return 100.0 * abs(measured - true) / abs(true)


def summarise(cases):
    rows = []
    for condition in CONDITIONS:
        mine = [c for c in cases if c["condition"] == condition]
        for name in FIGURES:
            errs, inside = [], []
            for case in mine:
                result = case["measured"]
                if result is None or name not in case["truth"]:
                    continue
                figure = result.figures.get(name)
                if figure is None:
                    continue
                true = case["truth"][name]
                if name == "height" and not (case["rim"] and case["base"]):
                    continue  # the whole vessel's height only
                errs.append(error(name, figure.value, true))
                inside.append(abs(figure.value - true) <= figure.plusminus)
            if not errs:
                continue
            goal = GOALS.get((name, condition), GOALS.get((name, None)))
            rows.append((condition, name, len(errs), float(np.median(errs)),
                         float(np.percentile(errs, 90)), float(np.mean(inside)), goal))
    return rows


def orientation_rate(cases):
    good = [c for c in cases if c["measured"] is not None]
    return sum(c["up_ok"] for c in good), len(good)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="vessels per kind and condition")
    parser.add_argument("--vertices", type=int, default=15000)
    parser.add_argument("--noise", type=float, default=0.1,
                        help="noise along normals, fraction of the mean edge length")
    parser.add_argument("--refits", type=int, default=8)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks/results/measure_accuracy.md")
    args = parser.parse_args()

    cases = []
    for seed in range(args.seeds):
        for kind in KINDS:
            for condition in CONDITIONS:
                case = run_case(kind, condition, seed, args.vertices, args.noise, args.refits)
                case.update(kind=kind, condition=condition, seed=seed)
                result = case["measured"]
                cases.append(case)
                status = "no axis" if result is None else f"parts {','.join(result.parts)}"
                print(f"{kind:7s} {condition:15s} seed {seed}: {status}, "
                      f"{case['seconds']:.1f} s", file=sys.stderr, flush=True)

    rows = summarise(cases)
    up_ok, measured = orientation_rate(cases)
    no_axis = sum(c["measured"] is None for c in cases)
    part_ok = [c for c in cases if c["measured"] is not None]
    rim_ok = sum(("rim" in c["measured"].parts) == c["rim"] for c in part_ok)
    base_ok = sum(("base" in c["measured"].parts) == c["base"] for c in part_ok)
    lines = [
        "# Measurement accuracy",
        "",
        f"`python benchmarks/measure_accuracy.py --seeds {args.seeds} --vertices "
        f"{args.vertices} --noise {args.noise} --refits {args.refits}`: {len(cases)} pieces "
        f"({', '.join(KINDS)}; {args.seeds} of each kind per condition), 100 mm tall, random "
        f"pose, noise {args.noise} of the mean edge length along the normals; axis and support "
        f"detected (`detect_axis`), then `measure` with {args.refits} axis refits.",
        "",
        f"Machine: {machine()}, shared with other work.",
        "",
        f"No axis found: {no_axis} of {len(cases)}. Up (base to rim) right: {up_ok} of "
        f"{measured}. Rim present/absent right: {rim_ok} of {measured}; base: {base_ok} of "
        f"{measured}. Median time per piece (detect + measure): "
        f"{np.median([c['seconds'] for c in cases]):.1f} s.",
        "",
        "Errors in percent of the true value (EVE: percentage points); *within +/-* is the "
        "share of pieces whose truth lies inside the reported +/-.",
        "",
        "| condition | figure | n | median error | 90th pct error | within +/- | goal |",
        "|---|---|---|---|---|---|---|",
    ]
    for condition, name, n, med, p90, inside, goal in rows:
        unit = " pts" if name.endswith("eve") else " %"
        goal_text = "" if goal is None else f"<= {goal:g}{unit}"
        lines.append(f"| {condition} | {name} | {n} | {med:.2f}{unit} | {p90:.2f}{unit} | "
                     f"{100 * inside:.0f} % | {goal_text} |")
    text = "\n".join(lines) + "\n"
    write_result(args.out, text)
    print(text)


if __name__ == "__main__":
    main()
