"""Speed and peak memory of `detect` at about 10k, 50k and 200k vertices.

Each size runs in a fresh process so that its peak resident memory is its
own. The robust normal-line fit (the classical method) is timed on the same
mesh in the same process, as the yardstick; ratios against it are steadier
than seconds on a shared machine. The paper's pipeline (300 eigenpairs on
the full mesh) is timed too, at the sizes given by `--paper-sizes`.

Run from the repository root::

    python benchmarks/speed.py [--sizes 10000,50000,200000] [--paper-sizes 10000,50000]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TARGETS = {50000: 3.0, 200000: 20.0}  # seconds on 2 cores
MEMORY_TARGET_MB = {200000: 2048}


def measure(n_vertices, method, seed):
    """Run in a child process: one detection on a fresh pot; print a JSON line."""
    import numpy as np

    from core.detect import detect_axis
    from core.normal_line_fit import normal_line_axis_mesh
    from core.synthetic import add_noise, break_pot, cut_pot, make_pot, random_pose

    rng = np.random.default_rng(seed)
    pot = make_pot("jar", rng=rng, n_vertices=int(n_vertices * 1.6), handles=1, bumps=1)
    pot = cut_pot(pot, keep=0.6, rng=rng)
    pot = break_pot(pot, fragments=1, size=0.12, rng=rng)
    pot = random_pose(add_noise(pot, 0.05, rng=rng), rng=rng)
    start = time.perf_counter()
    normal_line_axis_mesh(pot.V, pot.F, rng=0)
    normal_lines = time.perf_counter() - start
    start = time.perf_counter()
    result = detect_axis(pot.V, pot.F, method=method, rng=0)
    total = time.perf_counter() - start
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({
        "vertices": len(pot.V), "method": method, "total": total, "normal_lines": normal_lines,
        "timings": result.timings, "peak_mb": peak_mb,
        "angle": None if result.axis is None else result.axis.angle_to(pot.axis),
    }))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10000,50000,200000")
    parser.add_argument("--paper-sizes", default="10000,50000")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "speed.md")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        measure(int(args.child[0]), args.child[1], int(args.child[2]))
        return 0

    runs = [(int(n), "default") for n in args.sizes.split(",") if n]
    runs += [(int(n), "paper") for n in args.paper_sizes.split(",") if n]
    rows = []
    for n, method in runs:
        proc = subprocess.run([sys.executable, __file__, "--child", str(n), method, str(args.seed)],
                              capture_output=True, text=True, cwd=ROOT)
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            raise SystemExit(f"the run at {n} vertices ({method}) failed")
        rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        print(f"{method} {rows[-1]['vertices']} vertices: {rows[-1]['total']:.2f} s", flush=True)

    stages = []
    for row in rows:
        stages += [s for s in row["timings"] if s not in stages]
    lines = [
        "# Speed of detect",
        "",
        f"Machine: {os.cpu_count()} cores ({platform.machine()}), Python "
        f"{platform.python_version()}; one process per row, OMP/OpenBLAS threads as set in "
        f"the environment ({os.environ.get('OMP_NUM_THREADS', 'unset')}). Broken jar with a "
        "handle, 60 % kept, random pose. Seconds; peak resident memory of the whole process.",
        "",
        "| method | vertices | total (s) | target (s) | normal-line fit (s) | ratio to it | "
        "peak memory (MB) | angle error (deg) | "
        + " | ".join(stages) + " |",
        "|" + "---|" * (8 + len(stages)),
    ]
    for row in rows:
        n = row["vertices"]
        target = next((t for size, t in TARGETS.items() if abs(n - size) < 0.3 * size), None)
        target = "" if target is None or row["method"] == "paper" else f"<= {target:g}"
        angle = "none" if row["angle"] is None else f"{row['angle']:.3f}"
        cells = [f"{row['timings'].get(s, 0.0):.2f}" for s in stages]
        lines.append(
            f"| {row['method']} | {n} | {row['total']:.2f} | {target} | {row['normal_lines']:.2f} "
            f"| {row['total'] / max(row['normal_lines'], 1e-9):.0f}x | {row['peak_mb']:.0f} "
            f"| {angle} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
