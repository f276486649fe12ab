"""Seconds and peak memory per repair through `core.repair.repair`, by mode and extras.

Broken pots (one chunk of 0.2 of the diagonal, one handle) at the sizes given;
the support is measured for the true axis. Each pot is made once in a child
process and every row (a repair, or the detection of the pot's axis) runs in
a fresh one, so that the peak resident memory of a row is that of the row
alone (its input loaded). The detection is the yardstick (a repair is quoted
as a multiple of it, steadier than seconds on a shared machine), and rotate
mode with rigid copies (no non-rigid ICP) the baseline of the blend's cost.

Run from the repository root::

    python benchmarks/repair_speed.py [--sizes 10000,50000] [--kinds vase,jar] [--runs all]

``--sizes 1000000 --runs rotate+piece,auto`` measures the dense-scan targets
(rotate with the missing piece within 60 s and 4 GB at about 1M vertices).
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

from benchmarks.common import RESULTS, command, machine, run_child, write_result  # noqa: E402

TARGET_SECONDS = {50000: 30.0, 1000000: 60.0}  # per repair on 2 cores
TARGET_MEMORY_MB = {1000000: 4096}
RUNS = {
    "baseline": ("rotate, rigid copies (baseline)", "rotate", False, {"blend": False}),
    "rotate": ("rotate", "rotate", False, {}),
    "rotate+piece": ("rotate + piece + profile", "rotate", True, {}),
    "revolve": ("revolve", "revolve", False, {}),
    "revolve+piece": ("revolve + piece", "revolve", True, {}),
    "auto": ("auto (default)", "auto", False, {}),
}


def make(kind, n_vertices, seed, path):
    """Child process: a broken pot, its true axis and its support, saved to `path`."""
    import numpy as np

    from core.support import symmetric_support
    from devtools.synthetic import break_pot, make_pot

    rng = np.random.default_rng(seed)
    pot = break_pot(make_pot(kind, rng=rng, n_vertices=n_vertices, handles=1), fragments=1,
                    size=0.2, rng=rng)
    mask = symmetric_support(pot.V, pot.axis, F=pot.F).mask
    np.savez(path, V=pot.V, F=pot.F, direction=pot.axis.direction, point=pot.axis.point,
             mask=mask)


def measure(path, run):
    """Child process: one repair (or, for run "detect", one detection); print a JSON line."""
    import numpy as np

    from core.axis import Axis
    from core.detect import detect_axis
    from core.repair import repair

    # The stopwatches of core read with the process clock: stages in CPU
    # seconds, which waiting for a core on a shared machine does not inflate.
    cpu_clock = types.SimpleNamespace(perf_counter=time.process_time)
    for name, module in list(sys.modules.items()):
        if name.startswith("core.") and getattr(module, "time", None) is time:
            module.time = cpu_clock
    data = np.load(path)
    V, F, mask = data["V"], data["F"], data["mask"]
    axis = Axis(data["direction"], data["point"])
    start, cpu = time.perf_counter(), time.process_time()
    if run == "detect":
        result, fill = detect_axis(V, F, rng=0), 0
    else:
        _, mode, extras, options = RUNS[run]
        result = repair(V, F, axis, mask, mode=mode, want_piece=extras, want_profile=extras,
                        rng=0, **options)
        fill = len(result.fill[1])
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    print(json.dumps({
        "vertices": len(V), "seconds": seconds, "cpu": cpu, "fill": fill,
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "stages": {k: v for k, v in result.timings.items() if k != "total"},
    }))


def _child(*args):
    out = run_child(__file__, *args)
    return json.loads(out.strip().splitlines()[-1]) if args[0] == "measure" else None


def _near(table, n):
    return next((v for size, v in table.items() if abs(n - size) < 0.3 * size), None)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10000,50000")
    parser.add_argument("--kinds", default="vase,jar")
    parser.add_argument("--runs", default="all",
                        help="comma-separated keys of RUNS (" + ", ".join(RUNS) + ") or all")
    parser.add_argument("--seed", type=int, default=2)
    parser.add_argument("--out", type=Path, default=RESULTS / "repair_speed.md")
    parser.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        if args.child[0] == "make":
            make(args.child[1], int(args.child[2]), int(args.child[3]), args.child[4])
        else:
            measure(args.child[1], args.child[2])
        return 0
    runs = list(RUNS) if args.runs == "all" else args.runs.split(",")
    unknown = [r for r in runs if r not in RUNS]
    if unknown:
        raise SystemExit(f"unknown runs {unknown}; choose from {list(RUNS)}")

    rows, load = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for size in [int(s) for s in args.sizes.split(",")]:
            for kind in args.kinds.split(","):
                path = Path(tmp) / f"{kind}_{size}.npz"
                _child("make", kind, size, args.seed, path)
                load.append(os.getloadavg()[0])
                detect = _child("measure", path, "detect")
                for run in runs:
                    load.append(os.getloadavg()[0])
                    row = _child("measure", path, run)
                    rows.append((kind, RUNS[run][0], row, detect))
                    print(kind, row["vertices"], run, f"{row['seconds']:.1f} s",
                          f"{row['peak_mb']:.0f} MB", f"(load {load[-1]:.1f})", flush=True)

    lines = [
        "# Repair speed (core.repair.repair)",
        "",
        f"Machine: {machine()}, shared with other jobs (read the ratios and the CPU "
        f"seconds, not the wall seconds); 1-minute load average {min(load):.1f}-"
        f"{max(load):.1f} while the rows ran. Command: "
        f"`{command('repair_speed.py', argv)}`.",
        "",
        "Broken pots (one chunk of 0.2 of the diagonal, one handle), true axis, support "
        "from `core.support.symmetric_support`. One fresh process per row; peak memory is "
        "its resident peak, input included. x detect: the repair's CPU seconds over the "
        "axis detection's on the same mesh (its own process, same run). Baseline: rotate "
        "mode with rigid copies. Stages in CPU seconds (nested: a mode's total includes its "
        "parts). Targets: at most 30 s per repair at about 50k vertices; "
        "at about 1M, rotate with the missing piece within 60 s and 4096 MB.",
        "",
        "| pot | vertices | run | seconds | CPU (s) | x detect | peak memory (MB) "
        "| fill triangles | stages (CPU s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for kind, label, row, detect in rows:
        stages = ", ".join(f"{k} {v:.1f}" for k, v in row["stages"].items() if v >= 0.05)
        lines.append(
            f"| {kind} | {row['vertices']} | {label} | {row['seconds']:.1f} | {row['cpu']:.1f} "
            f"| {row['cpu'] / detect['cpu']:.2f} | {row['peak_mb']:.0f} "
            f"| {row['fill']} | {stages} |")
    lines.append("")
    for size, target in TARGET_SECONDS.items():
        same = [(label, row) for _, label, row, _ in rows
                if _near({size: True}, row["vertices"])]
        if _near(TARGET_MEMORY_MB, size) is not None:
            same = [(label, row) for label, row in same if label.startswith("rotate + piece")]
        if not same:
            continue
        label, slowest = max(same, key=lambda item: item[1]["cpu"])
        # Judged on CPU seconds: a run with one thread takes about that long on
        # a quiet machine, whatever the load was here.
        verdict = "met" if slowest["cpu"] <= target else "missed"
        memory = _near(TARGET_MEMORY_MB, size)
        peak = max(row["peak_mb"] for _, row in same)
        extra = "" if memory is None else (
            f"; peak memory {peak:.0f} MB (target {memory}, "
            f"{'met' if peak <= memory else 'missed'})")
        lines.append(f"Slowest counted repair at about {size} vertices ({slowest['vertices']}): "
                     f"{slowest['cpu']:.1f} CPU "
                     f"seconds ({slowest['seconds']:.1f} s wall), {label} (target "
                     f"{target:.0f} s, {verdict}){extra}.")
    text = "\n".join(lines) + "\n"
    print(text)
    write_result(args.out, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
