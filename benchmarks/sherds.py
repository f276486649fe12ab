"""Axis detection on generated sherds: right, refused or confidently wrong.

A generated pot (`devtools.synthetic.make_pot`, several kinds and seeds) is
shattered into `n` Voronoi sherds through both walls, as `shatter_pot` does
(ragged borders from a small warp of space); one sherd of about 1/n of the
vessel, drawn at random among those of the wall (not the floor), is kept,
roughened with noise along the normals (5 % of the mean edge length) and
posed at random. The default detector and the robust normal-line fit then
estimate its axis.

Outcomes per case:

- right: angle < 2 deg and offset < 1 % of the *vessel's* diagonal (the
  offset measured near the sherd's centroid), which is what a restorer
  needs to complete the vessel;
- refused: no axis, with the reason (the normal-line fit never refuses);
- wrong: an axis outside that tolerance. Detect returns an axis only at
  confidence >= `min_confidence` (0.5), so every wrong axis of detect is a
  confident wrong axis, the worst outcome for a restorer.

Run from the repository root::

    python benchmarks/sherds.py            # 3 sizes x 4 kinds x 4 seeds, about 10 min
    python benchmarks/sherds.py --quick    # 3 sizes x 4 kinds x 1 seed
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import command, machine, write_result  # noqa: E402
from core.detect import detect_axis  # noqa: E402
from core.normal_line_fit import normal_line_axis_mesh  # noqa: E402
from devtools import synthetic  # noqa: E402

SIZES = (5, 10, 20)
KINDS = ("vase", "bowl", "bottle", "jar")
RIGHT_ANGLE = 2.0  # degrees
RIGHT_OFFSET = 0.01  # fraction of the vessel's diagonal
POT_VERTICES = 30_000
NOISE = 0.05  # fraction of the mean edge length


def make_sherd(kind, pieces, seed, pot_vertices=POT_VERTICES):
    """One posed sherd of about 1/`pieces` of a generated vessel.

    Returns
    -------
    sherd : synthetic.Pot
        Posed, with its true axis.
    vessel_diag : float
        The (posed) vessel's bounding-box diagonal.
    share : float
        The sherd's share of the vessel's area.
    """
    rng = np.random.default_rng([seed, pieces, KINDS.index(kind) if kind in KINDS else 99])
    pot = synthetic.make_pot(kind, rng=rng, n_vertices=pot_vertices)
    C = pot.V[pot.F].mean(axis=1)
    area = 0.5 * np.linalg.norm(np.cross(pot.V[pot.F[:, 1]] - pot.V[pot.F[:, 0]],
                                         pot.V[pot.F[:, 2]] - pot.V[pot.F[:, 0]]), axis=1)
    diag = float(np.linalg.norm(np.ptp(pot.V, axis=0)))
    seeds = C[rng.choice(len(C), size=pieces, replace=False, p=area / area.sum())]
    waves = rng.normal(size=(3, 3)) * 20.0 / diag
    warp = 0.01 * diag * np.sin(C @ waves + rng.uniform(0, 2 * np.pi, 3))
    _, cell = cKDTree(seeds).query(C + warp)
    # A wall sherd: its seed off the floor (a floor sherd is flat, its axis undetermined).
    radius = np.hypot(seeds[:, 0], seeds[:, 2])
    walls = np.flatnonzero(radius > 0.5 * np.median(np.hypot(C[:, 0], C[:, 2])))
    chosen = int(rng.choice(walls)) if len(walls) else int(rng.integers(pieces))
    keep = cell == chosen
    piece = synthetic._keep_faces(pot, keep, f"sherd 1/{pieces}", min_part=0.05)
    share = float(area[keep].sum() / area.sum())
    piece = synthetic.add_noise(piece, NOISE, rng=rng)
    posed = synthetic.random_pose(piece, rng=rng)
    scale = np.linalg.norm(posed.V[1] - posed.V[0]) / np.linalg.norm(piece.V[1] - piece.V[0])
    return posed, diag * scale, share


def _detect(V, F, seed):
    r = detect_axis(V, F, rng=seed)
    return r.axis, r.reason, r.confidence


def _normal_lines(V, F, seed):
    return normal_line_axis_mesh(V, F, rng=seed), None, None


METHODS = {"detect": _detect, "normal_lines": _normal_lines}


def classify(axis, truth, centre, vessel_diag):
    """('right' | 'wrong' | 'refused', angle, offset as a fraction of the vessel diagonal)."""
    if axis is None:
        return "refused", None, None
    angle = axis.angle_to(truth)
    offset = axis.offset_to(truth, centre) / vessel_diag
    ok = angle < RIGHT_ANGLE and offset < RIGHT_OFFSET
    return ("right" if ok else "wrong"), angle, offset


def run(sizes, kinds, seeds, methods, progress=print):
    cases = []
    for pieces in sizes:
        for kind in kinds:
            for seed in seeds:
                sherd, vessel_diag, share = make_sherd(kind, pieces, seed)
                centre = sherd.V.mean(axis=0)
                for name in methods:
                    start = time.perf_counter()
                    axis, reason, confidence = METHODS[name](sherd.V, sherd.F, seed)
                    seconds = time.perf_counter() - start
                    outcome, angle, offset = classify(axis, sherd.axis, centre, vessel_diag)
                    cases.append({"size": pieces, "kind": kind, "seed": seed, "method": name,
                                  "vertices": len(sherd.V), "share": share,
                                  "outcome": outcome, "angle": angle, "offset": offset,
                                  "confidence": confidence, "reason": reason,
                                  "seconds": seconds})
                    c = cases[-1]
                    detail = (c["reason"] if outcome == "refused"
                              else f"{angle:.2f} deg, {100 * offset:.2f} %")
                    progress(f"1/{pieces:<3d} {kind:7s} seed {seed} {len(sherd.V):5d} v "
                             f"{name:13s} {outcome:8s} {detail}"
                             + (f" (confidence {confidence:.2f})" if confidence else ""))
    return cases


def _median(cases, key, factor=1.0):
    return f"{factor * np.median([c[key] for c in cases]):.2f}" if cases else "-"


def table(cases, sizes, methods):
    lines = ["| method | sherd | cases | vertices (median) | right | refused | wrong "
             "| median angle of the right (deg) | median offset of the right (% vessel diag) "
             "| median time (s) |", "|---" * 10 + "|"]
    for name in methods:
        for pieces in sizes:
            sel = [c for c in cases if c["method"] == name and c["size"] == pieces]
            if not sel:
                continue
            right = [c for c in sel if c["outcome"] == "right"]
            counts = {o: sum(c["outcome"] == o for c in sel) for o in ("right", "refused", "wrong")}
            lines.append(
                f"| {name} | 1/{pieces} | {len(sel)} "
                f"| {int(np.median([c['vertices'] for c in sel]))} | {counts['right']} "
                f"| {counts['refused']} | {counts['wrong']} | {_median(right, 'angle')} "
                f"| {_median(right, 'offset', 100.0)} | {_median(sel, 'seconds')} |")
    return "\n".join(lines)


def details(cases):
    lines = []
    for c in cases:
        if c["outcome"] == "right":
            continue
        what = (c["reason"] if c["outcome"] == "refused" else
                f"{c['angle']:.1f} deg, {100 * c['offset']:.2f} % of the vessel diagonal"
                + (f", confidence {c['confidence']:.2f}" if c["confidence"] is not None else ""))
        lines.append(f"- {c['method']}, 1/{c['size']} {c['kind']} seed {c['seed']} "
                     f"({c['vertices']} vertices): {c['outcome']}: {what}")
    return "\n".join(lines) if lines else "None."


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one seed per kind and size")
    parser.add_argument("--seeds", type=int, default=4, help="seeds per kind and size")
    parser.add_argument("--sizes", default=",".join(map(str, SIZES)),
                        help="comma-separated n: sherds of about 1/n of the vessel")
    parser.add_argument("--kinds", default=",".join(KINDS))
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--title", default="", help="a line saying what code was measured")
    args = parser.parse_args(argv)
    sizes = tuple(int(s) for s in args.sizes.split(",") if s.strip())
    kinds = tuple(k.strip() for k in args.kinds.split(",") if k.strip())
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    if any(m not in METHODS for m in methods) or any(k not in KINDS for k in kinds):
        parser.error(f"methods: {', '.join(METHODS)}; kinds: {', '.join(KINDS)}")
    seeds = range(1 if args.quick else args.seeds)
    out = args.out or ROOT / "benchmarks" / "results" / (
        "sherds_quick.md" if args.quick else "sherds.md")
    start = time.perf_counter()
    cases = run(sizes, kinds, seeds, methods)
    wall = time.perf_counter() - start
    text = table(cases, sizes, methods)
    print(text)
    body = (
        "# Axis detection on generated sherds\n\n"
        + (f"{args.title}\n\n" if args.title else "")
        + f"Machine: {machine()}. Command: `{command('sherds.py', argv)}`. "
        f"Wall time {wall / 60:.1f} min.\n\n"
        f"Each case is one wall sherd of about 1/n of a generated vessel ({POT_VERTICES} "
        f"vertices; kinds {', '.join(kinds)}; {len(seeds)} seeds), Voronoi borders through "
        f"both walls, noise {NOISE:g} of the mean edge length, posed at random. Right: "
        f"angle < {RIGHT_ANGLE:g} deg and offset < {100 * RIGHT_OFFSET:g} % of the vessel's "
        "diagonal. Wrong: an axis returned outside that (for detect, always with confidence "
        ">= 0.5). The normal-line fit never refuses.\n\n"
        f"{text}\n\n## Cases not right\n\n{details(cases)}\n")
    write_result(out, body)


if __name__ == "__main__":
    main()
