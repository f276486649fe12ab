"""Seconds per repair through `core.repair.repair`, both modes, with and without the extras.

Broken pots (one chunk of 0.2 of the diagonal, one handle) at the sizes given;
the support is measured for the true axis. For each pot the detection of its
axis is timed in the same run as the yardstick (a repair is quoted as a
multiple of it, steadier than seconds on a shared machine), and rotate mode
with rigid copies (no non-rigid ICP) as the baseline of the blend's cost.

Run from the repository root::

    python benchmarks/repair_speed.py [--sizes 10000,50000] [--kinds vase,jar]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from benchmarks.common import RESULTS, command, machine, median_time, write_result  # noqa: E402
from core.detect import detect_axis  # noqa: E402
from core.repair import repair  # noqa: E402
from core.support import symmetric_support  # noqa: E402
from devtools.synthetic import break_pot, make_pot  # noqa: E402

TARGET_SECONDS = 30.0  # per repair at about 50k vertices on 2 cores
RUNS = [
    ("rotate, rigid copies (baseline)", "rotate", False, {"blend": False}),
    ("rotate", "rotate", False, {}),
    ("rotate + piece + profile", "rotate", True, {}),
    ("revolve", "revolve", False, {}),
    ("revolve + piece", "revolve", True, {}),
]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10000,50000")
    parser.add_argument("--kinds", default="vase,jar")
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--out", type=Path, default=RESULTS / "repair_speed.md")
    args = parser.parse_args(argv)
    rows = []
    for size in [int(s) for s in args.sizes.split(",")]:
        for kind in args.kinds.split(","):
            rng = np.random.default_rng(args.seed)
            pot = break_pot(make_pot(kind, rng=rng, n_vertices=size, handles=1), fragments=1,
                            size=0.2, rng=rng)
            mask = symmetric_support(pot.V, pot.axis, F=pot.F).mask
            detect_s, _ = median_time(1, detect_axis, pot.V, pot.F, rng=0)
            for label, mode, extras, options in RUNS:
                s, result = median_time(1, repair, pot.V, pot.F, pot.axis, mask, mode=mode,
                                        want_piece=extras, want_profile=extras, rng=0,
                                        **options)
                stages = ", ".join(f"{k} {v:.1f}" for k, v in result.timings.items()
                                   if k != "total" and v >= 0.05)
                rows.append((kind, len(pot.V), label, s, s / detect_s, len(result.fill[1]),
                             stages))
                print(rows[-1], flush=True)

    lines = [
        "# Repair speed (core.repair.repair)",
        "",
        f"Machine: {machine()}, shared with other jobs (read the ratios, not the absolute "
        f"seconds). Command: `{command('repair_speed.py', argv)}`.",
        "",
        "Broken pots (one chunk of 0.2 of the diagonal, one handle), true axis, support "
        "from `core.support.symmetric_support`. x detect: the repair's seconds over the "
        "axis detection's on the same mesh in the same run. Baseline: rotate mode with "
        f"rigid copies. Target: at most {TARGET_SECONDS:.0f} s per repair at about 50k "
        "vertices.",
        "",
        "| pot | vertices | run | seconds | x detect | fill triangles | stages (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [f"| {k} | {n} | {label} | {s:.1f} | {ratio:.2f} | {fill} | {stages} |"
              for k, n, label, s, ratio, fill, stages in rows]
    slowest = max(s for _, n, _, s, _, _, _ in rows if n >= 40000) if any(
        n >= 40000 for _, n, *_ in rows) else None
    if slowest is not None:
        verdict = "met" if slowest <= TARGET_SECONDS else "missed"
        lines += ["", f"Slowest repair at about 50k vertices: {slowest:.1f} s (target {verdict})."]
    text = "\n".join(lines) + "\n"
    print(text)
    write_result(args.out, text)


if __name__ == "__main__":
    main()
