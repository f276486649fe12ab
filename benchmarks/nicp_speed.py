"""Speed of the non-rigid ICP and of the rotate-mode repair.

Part 1 registers a smoothly swollen copy of a synthetic pot back onto the
pot at several vertex counts and reports seconds, inner iterations,
conjugate-gradient steps and how much the mean distance to the target
dropped. The baseline, run on the same registrations, solves the same
normal equations exactly with a sparse LU factorisation (SuperLU) at every
inner iteration instead of the preconditioned conjugate gradients.

Part 2 repairs broken pots of about the given size with `repair_rotate`,
with the true axis and with an axis tilted by 1 degree and moved by 0.3 %
of the diagonal (the accuracy detection reaches), the latter also with
rigid copies (no non-rigid blend) as the baseline, and reports seconds,
copies placed and the congruence E = vol(O n C) / vol(O u C) (paper, eq. 6)
of the input and of the repair against the intact pot, from 100k random
points classified by libigl's fast winding number.

Run from the repository root::

    python benchmarks/nicp_speed.py --sizes 10000,20000,50000 --baseline-max 20000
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

from benchmarks.common import RESULTS, command, machine, write_result  # noqa: E402
from core.axis import Axis  # noqa: E402
from core.meshutil import bounding_box_diagonal  # noqa: E402
from core.nicp import NonRigidICP  # noqa: E402
from core.repair_rotate import repair_rotate  # noqa: E402
from devtools.synthetic import break_pot, cut_pot, make_pot, swell  # noqa: E402


def register(pot, source, baseline):
    """Register `source` onto the pot; the baseline solves every step exactly (sparse LU)."""
    registration = NonRigidICP(source, pot.F, pot.V, pot.F,
                               solver="direct" if baseline else "cg")
    t = time.perf_counter()
    out = registration.run()
    seconds = time.perf_counter() - t + registration.timings["setup"]
    before = np.sqrt(igl.point_mesh_squared_distance(source, pot.V, pot.F)[0]).mean()
    after = np.sqrt(igl.point_mesh_squared_distance(out, pot.V, pot.F)[0]).mean()
    return {
        "seconds": seconds,
        "inner": len(registration.iterations),
        "cg": sum(it["cg_steps"] for it in registration.iterations),
        "reduction": before / max(after, 1e-300),
        "out": out,
    }


def congruence(intact, V, F, points):
    inside = igl.fast_winding_number(intact.V, intact.F, points) > 0.5
    other = igl.fast_winding_number(V, F, points) > 0.5
    return (inside & other).sum() / (inside | other).sum()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", default="10000,20000,50000")
    parser.add_argument("--baseline-max", type=int, default=20000,
                        help="run the exact-solve baseline up to this many vertices")
    parser.add_argument("--repair-vertices", type=int, default=50000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path,
                        default=RESULTS / "nicp_speed.md")
    args = parser.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",") if s.strip()]

    lines = ["## Non-rigid ICP: swollen pot registered onto the pot", "",
             "| vertices | method | seconds | inner iterations | CG steps | distance reduced | "
             "max vertex difference to exact (x diag) |",
             "|---|---|---|---|---|---|---|"]
    for n in sizes:
        pot = make_pot("vase", rng=args.seed, n_vertices=n)
        source, _ = swell(pot, 0.006)
        diag = bounding_box_diagonal(pot.V)
        fast = register(pot, source, baseline=False)
        exact = register(pot, source, baseline=True) if n <= args.baseline_max else None
        difference = (f"{np.abs(fast['out'] - exact['out']).max() / diag:.1e}"
                      if exact else "")
        lines.append(f"| {len(pot.V)} | PCG (default) | {fast['seconds']:.2f} | {fast['inner']} | "
                     f"{fast['cg']} | {fast['reduction']:.0f}x | {difference} |")
        if exact:
            lines.append(f"| {len(pot.V)} | exact LU (baseline) | {exact['seconds']:.2f} | "
                         f"{exact['inner']} | - | {exact['reduction']:.0f}x | |")
        print(lines[-1] if not exact else "\n".join(lines[-2:]), flush=True)

    lines += ["", f"## Rotate repair, about {args.repair_vertices} vertices before damage", "",
              "| case | axis | vertices | seconds | of which NICP | copies | coverage | "
              "E input | E repaired | missing volume won back |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    rng = np.random.default_rng(args.seed)
    cases = []
    for kind in ("vase", "jar", "bowl"):
        pot = make_pot(kind, rng=rng, n_vertices=args.repair_vertices)
        cases.append((f"{kind}, one chunk 0.2", pot, break_pot(pot, 1, 0.2, rng=rng)))
        cases.append((f"{kind}, cut to 0.6", pot, cut_pot(pot, keep=0.6, rng=rng)))
    points_rng = np.random.default_rng(1)
    for name, intact, broken in cases:
        diag = bounding_box_diagonal(intact.V)
        points = points_rng.uniform(intact.V.min(axis=0), intact.V.max(axis=0), (100000, 3))
        e_input = congruence(intact, broken.V, broken.F, points)
        tilt = np.radians(1.0)
        tilted = Axis([np.sin(tilt), np.cos(tilt), 0.0], [0.003 * diag, 0, 0])
        runs = [("true", intact.axis, True), ("1 deg, 0.3 %", tilted, True),
                ("1 deg, 0.3 %, rigid copies", tilted, False)]
        for axis_name, axis, blend in runs:
            t = time.perf_counter()
            result = repair_rotate(broken.V, broken.F, axis, ~broken.handle, blend=blend)
            seconds = time.perf_counter() - t
            e_repaired = congruence(intact, result.repaired_V, result.repaired_F, points)
            won = (e_repaired - e_input) / (1 - e_input)
            lines.append(
                f"| {name} | {axis_name} | {len(broken.V)} | {seconds:.1f} | "
                f"{result.timings['nicp']:.1f} | {len(result.angles)} | "
                f"{result.coverage_before:.0%} -> {result.coverage_after:.0%} | "
                f"{e_input:.3f} | {e_repaired:.3f} | {won:.0%} |")
            print(lines[-1], flush=True)

    text = "\n".join(lines)
    write_result(args.out,
                 "# Non-rigid ICP and rotate-mode repair: speed\n\n"
                 f"Machine: {machine()}, shared with other jobs (read ratios, not absolute "
                 f"seconds). Command: `{command('nicp_speed.py', argv)}`.\n\n{text}\n")


if __name__ == "__main__":
    main()
