"""Axis accuracy on synthetic damaged pots, per amount of remaining surface.

For each partiality level (100 %, 75 %, 50 %, 25 % of the surface kept) it
makes N pots of mixed kinds with handles and bumps, irregular triangulation,
cuts them with a random cube and knocks out a chunk (except at 100 %), adds
mild noise along the normals and poses them randomly. Each method then
estimates the axis; the table gives per method and level the median and
90th-percentile angle error, the median offset (distance of the estimated
axis from the true one near the mesh centroid, as a fraction of the
bounding-box diagonal), the success rate (angle < 2 deg and offset < 1 %)
and the median time.

Run from the repository root::

    python benchmarks/axis_accuracy.py --n 20 --methods pca,normal_lines
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import igl
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import (  # noqa: E402
    RESULTS,
    command,
    machine,
    markdown_table,
    write_result,
)
from core.detect import detect_axis  # noqa: E402
from core.meshutil import bounding_box_diagonal  # noqa: E402
from core.normal_line_fit import normal_line_axis_mesh, pca_axis  # noqa: E402
from devtools.synthetic import (  # noqa: E402
    KINDS,
    add_noise,
    break_pot,
    cut_pot,
    make_pot,
    random_pose,
)

LEVELS = (1.0, 0.75, 0.5, 0.25)
SUCCESS_ANGLE = 2.0  # degrees
SUCCESS_OFFSET = 0.01  # fraction of the diagonal


# Name -> callable(V, F, rng) -> Axis or None.
METHODS = {
    "pca": lambda V, F, rng: pca_axis(V, F),
    "normal_lines": lambda V, F, rng: normal_line_axis_mesh(V, F, rng=rng),
    "detect": lambda V, F, rng: detect_axis(V, F, method="default", rng=rng).axis,
    "detect_paper": lambda V, F, rng: detect_axis(V, F, method="paper", rng=rng).axis,
}


def make_case(level, rng, vertices, noise, imperfection=0.0):
    """One posed, damaged pot keeping about `level` of its surface.

    The intact pot is made with `vertices / level` vertices so that what
    remains has about `vertices`. Returns the pot and the fraction of the
    surface area that remains.
    """
    kind = KINDS[rng.integers(len(KINDS))]
    pot = make_pot(kind, rng=rng, n_vertices=round(vertices / level),
                   handles=int(rng.integers(0, 3)), bumps=int(rng.integers(0, 4)),
                   imperfection=imperfection)
    area = igl.doublearea(pot.V, pot.F).sum()
    if level < 1.0:
        # The broken chunk takes about 1-2 % more of the area.
        pot = cut_pot(pot, keep=min(0.95, level + 0.01), rng=rng)
        pot = break_pot(pot, fragments=1, size=0.08, rng=rng)
    kept = igl.doublearea(pot.V, pot.F).sum() / area
    pot = random_pose(pot, rng=rng)
    if noise > 0:
        pot = add_noise(pot, noise, rng)
    return pot, kept


def run(n, seed, vertices, names, noise, imperfection=0.0, progress=print):
    unknown = [m for m in names if m not in METHODS]
    if unknown:
        raise SystemExit(f"unknown methods: {', '.join(unknown)} "
                         f"(known: {', '.join(METHODS)})")
    rows = []
    for li, level in enumerate(LEVELS):
        stats = {m: {"angle": [], "offset": [], "seconds": []} for m in names}
        kept, kept_area = [], []
        for i in range(n):
            case_rng = np.random.default_rng([seed, li, i])
            pot, fraction = make_case(level, case_rng, vertices, noise, imperfection)
            kept_area.append(fraction)
            diag = bounding_box_diagonal(pot.V)
            centroid = pot.V.mean(axis=0)
            kept.append(len(pot.V))
            for m in names:
                start = time.perf_counter()
                try:
                    axis = METHODS[m](pot.V, pot.F, np.random.default_rng([seed, li, i, 1]))
                except ValueError:
                    axis = None
                stats[m]["seconds"].append(time.perf_counter() - start)
                if axis is None:
                    stats[m]["angle"].append(90.0)
                    stats[m]["offset"].append(np.inf)
                else:
                    stats[m]["angle"].append(axis.angle_to(pot.axis))
                    stats[m]["offset"].append(axis.offset_to(pot.axis, centroid) / diag)
        progress(f"level {level:.0%}: {n} pots, median {int(np.median(kept))} vertices")
        for m in names:
            a, o = np.array(stats[m]["angle"]), np.array(stats[m]["offset"])
            rows.append({
                "method": m,
                "level": level,
                "median_angle": float(np.median(a)),
                "p90_angle": float(np.percentile(a, 90)),
                "median_offset": float(np.median(o)),
                "success": float(np.mean((a < SUCCESS_ANGLE) & (o < SUCCESS_OFFSET))),
                "seconds": float(np.median(stats[m]["seconds"])),
                "vertices": int(np.median(kept)),
                "kept_area": float(np.median(kept_area)),
            })
    return rows


def table(rows):
    header = ("method", "level", "area kept", "vertices", "median angle (deg)",
              "90th pct angle (deg)", "median offset (% diag)", "success", "median time (s)")
    cells = [(r["method"], f"{r['level']:.0%}", f"{r['kept_area']:.0%}", r["vertices"],
              f"{r['median_angle']:.3f}", f"{r['p90_angle']:.3f}",
              f"{100 * r['median_offset']:.3f}", f"{r['success']:.0%}", f"{r['seconds']:.3f}")
             for r in rows]
    return "\n".join(markdown_table(header, cells))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20, help="pots per partiality level")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--vertices", type=int, default=20000,
                        help="approximate vertices of each damaged pot")
    parser.add_argument("--methods", default="pca,normal_lines,detect,detect_paper",
                        help="comma-separated: pca, normal_lines, detect, detect_paper")
    parser.add_argument("--noise", type=float, default=0.05,
                        help="noise along normals, fraction of the mean edge length")
    parser.add_argument("--imperfection", type=float, default=0.0,
                        help="hand-made irregularity (oval, wobble), fraction of the radius")
    parser.add_argument("--out", type=Path, default=RESULTS / "axis_accuracy.md")
    args = parser.parse_args(argv)
    names = [m.strip() for m in args.methods.split(",") if m.strip()]
    rows = run(args.n, args.seed, args.vertices, names, args.noise, args.imperfection)
    text = table(rows)
    print(text)
    write_result(
        args.out,
        "# Axis accuracy on synthetic damaged pots\n\n"
        f"Machine: {machine()}. Command: `{command('axis_accuracy.py', argv)}`.\n\n"
        f"{args.n} pots per level (vase, bowl, bottle, jar; 0-2 handles, 0-3 bumps), about "
        f"{args.vertices} vertices each after damage, irregular triangulation, cut by a "
        "random cube and one chunk broken out (below 100 %), noise "
        f"{args.noise:g} x mean edge along normals, hand-made imperfection "
        f"{args.imperfection:g} x radius, random pose. Success: angle < "
        f"{SUCCESS_ANGLE:g} deg and offset < {100 * SUCCESS_OFFSET:g} % of the diagonal; "
        "a method that raises or returns no axis counts as 90 deg and infinite offset.\n\n"
        "Area kept and vertices are medians over the pots of a level.\n\n"
        f"{text}\n"
    )


if __name__ == "__main__":
    main()
