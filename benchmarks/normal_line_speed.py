"""Time of the robust normal-line fit against mesh size.

For posed jars with handles and bumps of 20k to 500k vertices it times
`fit_normal_lines` (points and normals given, the way a detector refines its
axis), `normal_line_axis_mesh` (validation, smoothed normals, fit) and, as
the baseline measured in the same run, `pca_axis`. Medians of a few runs.

Run from the repository root::

    python benchmarks/normal_line_speed.py --sizes 20000,200000
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import RESULTS, machine, median_time, write_result  # noqa: E402
from core.normal_line_fit import (  # noqa: E402
    fit_normal_lines,
    normal_line_axis_mesh,
    pca_axis,
    vertex_normals_and_areas,
)
from devtools.synthetic import make_pot, random_pose  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="20000,50000,200000,500000")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path,
                        default=RESULTS / "normal_line_speed.md")
    args = parser.parse_args(argv)
    lines = [
        "| vertices | fit_normal_lines (s) | normal_line_axis_mesh (s) | pca_axis (s) "
        "| fit / pca | angle error (deg) |",
        "|---|---|---|---|---|---|",
    ]
    for size in (int(s) for s in args.sizes.split(",")):
        pot = random_pose(make_pot("jar", rng=1, n_vertices=size, handles=2, bumps=3),
                          rng=2, noise=0.05)
        N, area = vertex_normals_and_areas(pot.V, pot.F, smoothing=2)
        t_fit, fit = median_time(args.repeats, fit_normal_lines, pot.V, N, area, rng=0)
        t_mesh, _ = median_time(args.repeats, normal_line_axis_mesh, pot.V, pot.F, rng=0)
        t_pca, _ = median_time(args.repeats, pca_axis, pot.V, pot.F)
        lines.append(f"| {len(pot.V)} | {t_fit:.3f} | {t_mesh:.3f} | {t_pca:.3f} "
                     f"| {t_fit / t_pca:.2f} | {fit.axis.angle_to(pot.axis):.4f} |")
        print(lines[-1])
    text = "\n".join(lines)
    print(text)
    write_result(
        args.out,
        "# Speed of the robust normal-line fit\n\n"
        f"Machine: {machine()}, shared with other jobs (read ratios, not absolute times). "
        f"Median of {args.repeats} runs. Posed jars with 2 handles and 3 bumps, noise 0.05 x "
        "mean edge. `normal_line_axis_mesh` includes mesh validation and two rounds of "
        "normal smoothing; `pca_axis` (also validating) is the baseline.\n\n"
        f"{text}\n"
    )


if __name__ == "__main__":
    main()
