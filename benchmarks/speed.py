"""Speed and peak memory of `detect` from 10k to 2M vertices.

Each size is generated in one child process and detected in a fresh one, so
that the peak resident memory of a row is that of the detection alone (with
its input loaded). The robust normal-line fit (the classical method) is
timed on the same mesh in the same process, as the yardstick; ratios of
CPU seconds against it are steadier than seconds on a shared machine, and
the CPU time of the detection is given beside its wall time, its stages in
CPU seconds. For dense meshes the same
mesh decimated to 50k vertices is detected too, to check that the full
resolution is at least as accurate. The paper's pipeline (300 eigenpairs on
the full mesh) is timed at the sizes given by `--paper-sizes`.

Run from the repository root::

    python benchmarks/speed.py [--sizes 10000,50000,200000,1000000,2000000] [--paper-sizes 10000]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
import types
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import machine, run_child, write_result  # noqa: E402

TARGETS = {50000: 2.0, 1000000: 10.0, 2000000: 20.0}  # seconds on 2 cores
MEMORY_TARGET_MB = {2000000: 3072}
COMPARE_DECIMATED_ABOVE = 500_000
DECIMATED_VERTICES = 50_000


def make(n_vertices, seed, path):
    """Child process: a broken, posed jar of about `n_vertices` vertices, saved to `path`."""
    import numpy as np

    from devtools.synthetic import add_noise, break_pot, cut_pot, make_pot, random_pose

    rng = np.random.default_rng(seed)
    pot = make_pot("jar", rng=rng, n_vertices=int(n_vertices * 1.6), handles=1, bumps=1)
    pot = cut_pot(pot, keep=0.6, rng=rng)
    pot = break_pot(pot, fragments=1, size=0.12, rng=rng)
    pot = random_pose(add_noise(pot, 0.05, rng=rng), rng=rng)
    np.savez(path, V=pot.V, F=pot.F, direction=pot.axis.direction, point=pot.axis.point)


def measure(path, method):
    """Child process: one detection on the saved mesh; print a JSON line."""
    import numpy as np

    import core.detect as detect_module
    from core.axis import Axis
    from core.detect import detect_axis
    from core.laplace import decimate
    from core.normal_line_fit import normal_line_axis_mesh

    # The detector's stopwatch read with the process clock: its stages in CPU
    # seconds, which waiting for a core on a shared machine does not inflate.
    detect_module.time = types.SimpleNamespace(perf_counter=time.process_time)
    data = np.load(path)
    V, F = data["V"], data["F"]
    truth = Axis(data["direction"], data["point"])
    start, cpu = time.perf_counter(), time.process_time()
    normal_line_axis_mesh(V, F, rng=0)
    normal_lines, normal_lines_cpu = time.perf_counter() - start, time.process_time() - cpu
    start, cpu = time.perf_counter(), time.process_time()
    result = detect_axis(V, F, method=method, rng=0)
    total, cpu = time.perf_counter() - start, time.process_time() - cpu
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    decimated = None
    if len(V) > COMPARE_DECIMATED_ABOVE and method == "default":
        U, G = decimate(V, F, DECIMATED_VERTICES)
        coarse = detect_axis(U, G, rng=0).axis
        decimated = None if coarse is None else coarse.angle_to(truth)
    print(json.dumps({
        "vertices": len(V), "method": method, "total": total, "cpu": cpu,
        "normal_lines": normal_lines, "normal_lines_cpu": normal_lines_cpu,
        "timings": result.timings, "peak_mb": peak_mb,
        "angle": None if result.axis is None else result.axis.angle_to(truth),
        "decimated_angle": decimated,
    }))


def _child(*args):
    return run_child(__file__, *args)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10000,50000,200000,1000000,2000000")
    parser.add_argument("--paper-sizes", default="10000,50000")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "speed.md")
    parser.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        if args.child[0] == "make":
            make(int(args.child[1]), int(args.child[2]), args.child[3])
        else:
            measure(args.child[1], args.child[2])
        return 0

    runs = [(int(n), "default") for n in args.sizes.split(",") if n]
    runs += [(int(n), "paper") for n in args.paper_sizes.split(",") if n]
    rows = []
    load = []
    with tempfile.TemporaryDirectory() as tmp:
        for n, method in runs:
            path = Path(tmp) / f"mesh_{n}.npz"
            if not path.exists():
                _child("make", n, args.seed, path)
            load.append(os.getloadavg()[0])
            out = _child("measure", path, method)
            rows.append(json.loads(out.strip().splitlines()[-1]))
            print(f"{method} {rows[-1]['vertices']} vertices: {rows[-1]['total']:.2f} s "
                  f"(load {load[-1]:.1f})", flush=True)

    stages = []
    for row in rows:
        stages += [s for s in row["timings"] if s not in stages]
    lines = [
        "# Speed of detect",
        "",
        f"Machine: {machine()}; one process per row; 1-minute load "
        f"average {min(load):.1f}-{max(load):.1f} while the rows ran (the machine was shared: "
        "wall times above the CPU time are waiting for a core). Broken jar with a handle, "
        "60 % kept, random pose. Seconds; the stages in CPU seconds; the ratio is of CPU "
        "seconds, detection over the normal-line fit on the same mesh in the same "
        "process; peak resident memory of the detecting process (its input included). "
        "Angle errors against the true axis; 'on 50k' is the same mesh decimated to 50k "
        "vertices first.",
        "",
        "| method | vertices | total (s) | CPU (s) | target (s) | normal-line fit (s) | "
        "its CPU (s) | ratio to it | peak memory (MB) | angle error (deg) | on 50k (deg) | "
        + " | ".join(stages) + " |",
        "|" + "---|" * (11 + len(stages)),
    ]
    for row in rows:
        n = row["vertices"]
        target = next((t for size, t in TARGETS.items() if abs(n - size) < 0.3 * size), None)
        target = "" if target is None or row["method"] == "paper" else f"<= {target:g}"
        memory = next((m for size, m in MEMORY_TARGET_MB.items() if abs(n - size) < 0.3 * size),
                      None)
        peak = f"{row['peak_mb']:.0f}" + ("" if memory is None or row["method"] == "paper"
                                          else f" (<= {memory})")
        angle = "none" if row["angle"] is None else f"{row['angle']:.3f}"
        coarse = "" if row["decimated_angle"] is None else f"{row['decimated_angle']:.3f}"
        cells = [f"{row['timings'].get(s, 0.0):.2f}" for s in stages]
        lines.append(
            f"| {row['method']} | {n} | {row['total']:.2f} | {row['cpu']:.2f} | {target} "
            f"| {row['normal_lines']:.2f} | {row['normal_lines_cpu']:.2f} "
            f"| {row['cpu'] / max(row['normal_lines_cpu'], 1e-9):.1f}x "
            f"| {peak} | {angle} | {coarse} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    print(text)
    write_result(args.out, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
