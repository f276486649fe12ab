"""Repair at any placement and scale: the same fill and piece, in about the same time.

A jar (about 20k vertices) whose neck was lost all round, a lip sherd left, is
repaired in auto mode with its missing piece at the origin in unit size, then
moved 1e7 along a slanted direction and scaled by 1e-9 to 1e6. The table
gives the seconds (and the ratio to the first row, measured in the same run),
the fill and piece sizes, and the largest distance of the fill, mapped back,
from the first row's fill (relative to the diagonal).

Run from the repository root::

    python benchmarks/repair_placement.py
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.axis import Axis  # noqa: E402
from core.repair import Repairer  # noqa: E402
from core.support import symmetric_support  # noqa: E402
from devtools.synthetic import break_band, make_pot  # noqa: E402

PLACEMENTS = [(0.0, 1.0), (1e7, 1.0), (0.0, 1e-6), (0.0, 1e-9), (0.0, 1e6), (1e7, 1e3)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path,
                        default=ROOT / "benchmarks" / "results" / "repair_placement.md")
    args = parser.parse_args()
    pot = make_pot("jar", rng=4, n_vertices=20_000)
    broken = break_band(pot, 0.62, 1.05, fragment=0.3, rng=5)
    mask = symmetric_support(broken.V, broken.axis, F=broken.F).mask
    diag = float(np.linalg.norm(np.ptp(broken.V, axis=0)))
    direction = np.array([1.0, -0.6, 0.3])
    lines = ["| offset | scale | seconds | ratio | piece seconds | fill triangles | "
             "piece triangles | fill deviation (diag) |", "|" + "---|" * 8]
    first = None
    for offset, scale in PLACEMENTS:
        shift = offset * direction
        axis = Axis(broken.axis.direction, broken.axis.point * scale + shift)
        t0 = time.perf_counter()
        result = Repairer(broken.V * scale + shift, broken.F, axis, mask).run(
            want_piece=True, rng=0)
        seconds = time.perf_counter() - t0
        fill = (result.fill[0] - shift) / scale
        if first is None:
            first = (seconds, fill)
        deviation = (float(np.abs(fill - first[1]).max()) / diag
                     if fill.shape == first[1].shape else float("nan"))
        lines.append(f"| {offset:g} | {scale:g} | {seconds:.2f} | {seconds / first[0]:.2f} | "
                     f"{result.timings.get('piece', float('nan')):.2f} | {len(result.fill[1])} | "
                     f"{len(result.piece[1])} | {deviation:.1e} |")
        print(lines[-1], flush=True)
    machine = (f"{os.cpu_count()} cores ({platform.machine()}), Python "
               f"{platform.python_version()}, numpy {np.__version__}, shared with other jobs")
    text = "\n".join(["# Repair at any placement and scale", "",
                      f"Machine: {machine}. Command: `python benchmarks/repair_placement.py`.",
                      "", f"Jar, about 20k vertices ({len(broken.V)} after the damage), neck "
                      "lost all round with a lip sherd; auto mode with the missing piece.", "",
                      *lines, ""])
    args.out.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
