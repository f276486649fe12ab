"""Placement and scale invariance of `detect`: the same pot far off, tiny and huge.

One broken, posed pot is detected where it is and again translated by up to
1e7 and scaled by 1e-6 to 1e6 (a scan in georeferenced metres, in microns,
in nanometre units...). Each row gives the detection time and its ratio to
the unmoved run measured in the same process, the angle between the axes
(after mapping back) and the offset as a fraction of the diagonal, and
the share of vertices whose support mask differs.

Run from the repository root::

    python benchmarks/placement.py [--vertices 20000]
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
from devtools.synthetic import add_noise, break_pot, cut_pot, make_pot, random_pose  # noqa: E402

PLACEMENTS = [(0.0, 1.0), (1e3, 1.0), (1e5, 1.0), (1e7, 1.0), (0.0, 1e-6), (0.0, 1e-3),
              (0.0, 1e3), (0.0, 1e6), (5e5, 1e3)]
TIME_RATIO_TARGET = 1.5


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vertices", type=int, default=20000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path,
                        default=ROOT / "benchmarks" / "results" / "placement.md")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    pot = make_pot("vase", rng=rng, n_vertices=int(args.vertices * 1.6), handles=1)
    pot = break_pot(cut_pot(pot, keep=0.6, rng=rng), size=0.12, rng=rng)
    pot = random_pose(add_noise(pot, 0.05, rng=rng), rng=rng)
    diag = float(np.linalg.norm(np.ptp(pot.V, axis=0)))

    rows, base, base_time = [], None, None
    for offset, scale in PLACEMENTS:
        V = pot.V * scale + offset
        start = time.perf_counter()
        result = detect_axis(V, pot.F, rng=0)
        seconds = time.perf_counter() - start
        axis = None
        if result.axis is not None:
            back = np.diag([1 / scale] * 3 + [1.0])
            back[:3, 3] = -offset / scale
            axis = result.axis.transformed(back)
        if base is None:
            base, base_time = (axis, result.support_mask), seconds
        angle = offset_frac = np.nan
        if axis is not None and base[0] is not None:
            angle = axis.angle_to(base[0])
            offset_frac = axis.offset_to(base[0], pot.V.mean(axis=0)) / diag
        differ = float(np.mean(result.support_mask != base[1]))
        rows.append((offset, scale, seconds, seconds / base_time, angle, offset_frac, differ))
        print(f"offset {offset:g}, scale {scale:g}: {seconds:.2f} s", flush=True)

    lines = [
        "# Placement and scale invariance of detect",
        "",
        f"Machine: {machine()} (at the end), shared. One broken vase, {len(pot.V)} vertices, "
        "detected as posed and then translated "
        "by `offset` (each coordinate) and scaled by `scale`. Time ratio to the first row "
        f"(target <= {TIME_RATIO_TARGET}); axis differences after mapping back.",
        "",
        "| offset | scale | time (s) | ratio | angle to unmoved (deg) | offset (% diag) | "
        "support mask differs |",
        "|---|---|---|---|---|---|---|",
    ]
    for offset, scale, seconds, ratio, angle, off, differ in rows:
        lines.append(f"| {offset:g} | {scale:g} | {seconds:.2f} | {ratio:.2f} | {angle:.2e} "
                     f"| {100 * off:.2e} | {100 * differ:.3f} % |")
    text = "\n".join(lines) + "\n"
    print(text)
    write_result(args.out, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
