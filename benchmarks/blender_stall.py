"""How long Blender's main thread is blocked during Detect and Repair, and how fast Esc is.

Runs inside Blender as a Python module (background mode), with the add-on
loaded from this source tree. Background Blender has no event loop (timers
and modal operators never run), so this script drives the interactive path
itself, as the modal operator does: the operator's gathering step on the
main thread, the worker process started, then a loop of its own that polls
the run every 10 ms (what the modal timer does each tick), then the
write-back. Every main-thread step is timed; the longest is the stall the
user would feel. The baseline is the same computation run on the main
thread (the synchronous `execute` path, what scripts get), measured in the
same run.

Esc latency: the run is cancelled 1 s and 3 s after it started (inside core:
libigl and fast-simplification calls that hold Python's lock); the time
from the cancel until the worker process has ended is reported.

Run from the repository root::

    python benchmarks/blender_stall.py [--faces 200000,1000000] [--no-baseline]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "blender"))

from benchmarks.common import load_addon, machine, write_result  # noqa: E402

STALL_GOAL = 0.1  # seconds
ESC_GOAL = 0.5  # seconds
TICK = 0.01  # seconds between polls of the run


def make_scan(bpy, faces, seed):
    """A broken jar with about `faces` triangles as the active object, randomly posed."""
    import numpy as np
    from axisym_bench.axisym_addon import scan
    from mathutils import Matrix
    from run_blender_tests import world_pose

    from devtools.synthetic import break_pot, make_pot

    rng = np.random.default_rng(seed)
    pot = make_pot("jar", rng=rng, n_vertices=int(0.56 * faces), handles=1)
    pot = break_pot(pot, fragments=1, size=0.2, rng=rng)
    bpy.ops.wm.read_homefile(use_empty=True)
    obj = bpy.data.objects.new("jar", scan.new_mesh("jar", pot.V, pot.F))
    bpy.context.scene.collection.objects.link(obj)
    obj.matrix_world = Matrix(world_pose(seed).tolist())
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    bpy.context.view_layer.update()
    return obj, len(pot.F)


def timed_run(bpy, name, settings):
    """Drive one interactive run; returns the main thread's step times and the outcome."""
    from run_blender_tests import start_run

    start = time.perf_counter()
    run, _ = start_run(bpy, name, **settings)
    start_seconds = time.perf_counter() - start
    longest_tick, longest_gap = 0.0, 0.0
    last = time.perf_counter()
    while True:
        tick = time.perf_counter()
        longest_gap = max(longest_gap, tick - last - TICK)  # blocked beyond the sleep
        done = run.done
        _ = (run.fraction, run.message)  # what the status bar shows each tick
        longest_tick = max(longest_tick, time.perf_counter() - tick)
        if done:
            break
        last = time.perf_counter()
        time.sleep(TICK)
    total = time.perf_counter() - start
    # The write-back, one step per modal tick: the longest step is what blocks.
    steps = run.finish_steps(bpy.context)
    finish_seconds, finish_total = 0.0, 0.0
    while True:
        step = time.perf_counter()
        try:
            next(steps)
        except StopIteration as end:
            status, reports = end.value
            break
        finally:
            took = time.perf_counter() - step
            finish_seconds, finish_total = max(finish_seconds, took), finish_total + took
    if status != {"FINISHED"}:
        raise SystemExit(f"{name} failed: {reports}")
    return {"start": start_seconds, "tick": max(longest_tick, longest_gap),
            "finish": finish_seconds, "total": total + finish_total}


def esc_latency(bpy, name, settings, after):
    """Seconds from cancelling a run `after` seconds in until its worker has ended."""
    from run_blender_tests import start_run

    run, _ = start_run(bpy, name, **settings)
    time.sleep(after)
    if run.done:
        return None  # finished before the cancel: nothing to measure
    start = time.perf_counter()
    run.cancel()
    latency = time.perf_counter() - start
    if run.job._process.poll() is None:
        raise SystemExit("the worker survived the cancel")
    run.finish(bpy.context)
    return latency


def baseline(bpy, name, settings):
    """Seconds the main thread is blocked by the synchronous path (operator `execute`)."""
    start = time.perf_counter()
    getattr(bpy.ops.axisym, name)(**settings)
    return time.perf_counter() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--faces", default="200000,1000000")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-baseline", action="store_true",
                        help="skip the synchronous runs (halves the time)")
    parser.add_argument("--output", type=Path,
                        default=ROOT / "benchmarks" / "results" / "blender_stall.md")
    args = parser.parse_args(argv)

    import bpy

    load_addon("axisym_bench", unregister_at_exit=True)
    repair_settings = {"mode": "REVOLVE", "make_repaired": True, "make_piece": True}
    rows = []
    for faces in [int(f) for f in args.faces.split(",")]:
        obj, n_faces = make_scan(bpy, faces, args.seed)
        for name, settings in (("detect_axis", {}), ("repair", repair_settings)):
            measured = timed_run(bpy, name, settings)
            escs = [esc_latency(bpy, name, settings, after) for after in (1.0, 3.0)]
            escs = [e for e in escs if e is not None]
            sync = None if args.no_baseline else baseline(bpy, name, settings)
            stall = max(measured["start"], measured["tick"], measured["finish"])
            rows.append((n_faces, name, measured, stall, max(escs) if escs else None, sync))
            print(rows[-1], flush=True)
            bpy.context.view_layer.objects.active = obj
        del obj

    def seconds(x):
        return "" if x is None else f"{x:.3f}"

    lines = [
        "# Main-thread stall and Esc latency in Blender",
        "",
        f"Machine: {machine()}, Blender {bpy.app.version_string} as a module, shared with "
        "other jobs. Command: `python benchmarks/blender_stall.py"
        f"{' --faces ' + args.faces if args.faces != '200000,1000000' else ''}`.",
        "",
        "The interactive path driven from a script (background Blender runs no modal "
        "operators): *start* is the operator's main-thread step (read the evaluated mesh, "
        "hand it to the worker process), *longest tick* the longest poll of the run (or "
        "wait beyond the 10 ms sleep), *finish* the longest step of the write-back "
        "(axis Empty and support; the repair's objects one per tick). *Longest stall* is "
        f"the largest of the three (goal < {STALL_GOAL} s). *In the main thread* is the "
        "baseline: the same run through the "
        "synchronous `execute` path (scripts), which blocks the main thread throughout. Esc: "
        "cancel 1 s and 3 s into the run, time until the worker process has ended (goal "
        f"< {ESC_GOAL} s), the larger shown. Repair: revolve mode with the repaired object "
        "and the printable piece.",
        "",
        "| faces | run | start (s) | longest tick (s) | finish (s) | longest stall (s) | "
        "goal met | Esc latency (s) | run (s) | in the main thread (s) | stall / main thread |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n_faces, name, m, stall, esc, sync in rows:
        ratio = "" if sync is None else f"{stall / sync:.3f}"
        met = "yes" if stall < STALL_GOAL and (esc is None or esc < ESC_GOAL) else "no"
        lines.append(f"| {n_faces} | {name.replace('_axis', '')} | {m['start']:.3f} | "
                     f"{m['tick']:.3f} | {m['finish']:.3f} | {stall:.3f} | {met} | "
                     f"{seconds(esc)} | {m['total']:.1f} | {seconds(sync)} | {ratio} |")
    worst = max(r[3] for r in rows)
    worst_esc = max((r[4] for r in rows if r[4] is not None), default=None)
    lines += ["", f"Longest stall: {worst:.3f} s (goal < {STALL_GOAL} s); longest Esc "
              f"latency: {seconds(worst_esc)} s (goal < {ESC_GOAL} s).", "",
              "The repair's longest step is building its largest output in Blender (the "
              "repaired object: the original and the revolved solid): bulk copies, except "
              "the face offsets, which Blender sets face by face (about 0.2 s per million "
              "faces here). Detection writes no mesh data, only the Empty and an array "
              "property."]
    text = "\n".join(lines) + "\n"
    write_result(args.output, text)
    print(text)
    return 0


if __name__ == "__main__":
    status = main()
    sys.stdout.flush()
    sys.exit(status)
