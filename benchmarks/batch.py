"""Throughput, scaling and overhead of `core.batch.run_batch` on generated broken pots.

Measures, on the same generated collection in one run (read ratios on a
shared machine, not absolute seconds):

- throughput in scans per hour per core, detect only and detect + rotate
  repair (goal: >= 1000 scans/hour/core detect only);
- scaling: `jobs=1` against `jobs=2` (goal >= 1.8x on 2 cores) and a Dask
  `LocalCluster` of 2 single-thread workers against the process pool
  (goal: within 10 %), with Dask's default settings and with the workers'
  profiler off;
- overhead of the batch layer: a `jobs=1` batch against the sum of the same
  scans' `read_mesh` + `detect_axis` times in one plain process (goal
  < 5 %), split into the one-off worker start, the thumbnails (the same
  loop drawing them too) and the rest; and against one `python -m core
  detect` process per scan.

Run from the repository root::

    python benchmarks/batch.py [--scans 16] [--repair-scans 4] [--vertices 50000]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import RESULTS, machine, write_result  # noqa: E402


def make_collection(folder, count, n_vertices, seed=0):
    """`count` broken, posed pots of about `n_vertices` vertices as PLY files."""
    import numpy as np

    from core.meshio import write_mesh
    from devtools.synthetic import add_noise, break_pot, cut_pot, make_pot, random_pose

    kinds = ("jar", "vase", "bowl", "bottle")
    sizes = []
    for i in range(count):
        rng = np.random.default_rng(seed + i)
        keep = 0.6 if i % 2 else 1.0
        pot = make_pot(kinds[i % len(kinds)], rng=rng, n_vertices=int(n_vertices / keep * 0.95),
                       handles=1)
        if keep < 1:
            pot = cut_pot(pot, keep=keep, rng=rng)
        pot = break_pot(pot, fragments=1, size=0.12, rng=rng)
        pot = random_pose(add_noise(pot, 0.05, rng=rng), rng=rng)
        write_mesh(Path(folder) / f"pot{i:03d}.ply", pot.V, pot.F)
        sizes.append(len(pot.V))
    return sizes


def cpu_seconds():
    """User + system CPU seconds of this process and of its finished children."""
    total = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        usage = resource.getrusage(who)
        total += usage.ru_utime + usage.ru_stime
    return total


class Timer:
    """Wall and CPU seconds (this process and the children it waited for) of a block,
    and the 1-minute load average at its end (other work on the machine shows there)."""

    def __enter__(self):
        self.wall, self.cpu = time.perf_counter(), cpu_seconds()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.wall
        self.cpu = cpu_seconds() - self.cpu
        self.load = os.getloadavg()[0]


def timed_batch(paths, out, **options):
    from core.batch import run_batch

    with Timer() as timer:
        rows = run_batch(paths, out, quiet=True, **options)
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        print(f"  note: {len(bad)} scans not ok: {bad[0]['status']} {bad[0]['error']}",
              file=sys.stderr)
    return timer, rows


def in_process_detect(paths, thumbnails=False):
    """read_mesh + detect_axis (+ the thumbnail PNG) of every scan in this one process."""
    from core.detect import detect_axis
    from core.meshio import read_mesh
    from core.thumbnail import png_bytes, render_thumbnail

    with Timer() as timer:
        for path in paths:
            V, F = read_mesh(path)
            found = detect_axis(V, F, rng=0)
            if thumbnails:
                png_bytes(render_thumbnail(V, F, found.support, found.axis))
    return timer


def cli_detect(paths, folder):
    """One `python -m core detect` process per scan, writing JSON and support."""
    Path(folder).mkdir(parents=True, exist_ok=True)
    with Timer() as timer:
        for path in paths:
            stem = Path(folder) / Path(path).stem
            subprocess.run([sys.executable, "-m", "core", "detect", str(path), "--json",
                            f"{stem}.json", "--support-npy", f"{stem}.npy", "--quiet"],
                           cwd=ROOT, check=True)
    return timer


def process_tree_cpu_seconds():
    """User + system CPU seconds of this process, its children and their children (live ones).

    Returns
    -------
    dict
        ``self``, ``children`` (the Dask workers) and ``grandchildren`` (their scan processes).
    """
    import psutil

    def seconds(processes):
        total = 0.0
        for process in processes:
            try:
                times = process.cpu_times()
            except psutil.NoSuchProcess:
                continue
            total += times.user + times.system
        return total

    me = psutil.Process()
    children = me.children()
    grandchildren = [g for child in children for g in child.children(recursive=True)]
    return {"self": seconds([me]), "children": seconds(children),
            "grandchildren": seconds(grandchildren)}


def dask_batch(folder, out, profiler=True):
    """A batch on a 2-worker LocalCluster (started before the timing, as a cluster would be).

    ``profiler=False`` turns the Dask workers' statistical profiler off: it
    samples only threads waiting for their scan processes, so is it worth its CPU?

    CPU: this process (client, scheduler, nannies), the Dask workers and the
    scan processes they start, read while all are alive; so it includes
    starting the scan processes, as the pool's CPU includes starting its
    workers.
    """
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.worker.profile.enabled": profiler}), \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                         dashboard_address=None) as cluster:
        before = process_tree_cpu_seconds()
        timer, rows = timed_batch([folder], out, scheduler=cluster.scheduler_address)
        after = process_tree_cpu_seconds()
    parts = {name: after[name] - before[name] for name in after}
    timer.cpu = sum(parts.values())
    timer.scans_cpu = parts["grandchildren"]
    return timer, rows


def worker_start():
    """Wall and CPU seconds to start one worker and import what a scan needs (a fresh process)."""
    with Timer() as timer:
        subprocess.run([sys.executable, "-c", "import core.batch, core.detect, core.thumbnail"],
                       cwd=ROOT, check=True)
    return timer


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scans", type=int, default=16, help="scans for detect-only runs")
    parser.add_argument("--repair-scans", type=int, default=4,
                        help="scans for the detect + rotate repair run")
    parser.add_argument("--vertices", type=int, default=50000)
    parser.add_argument("--out", type=Path, default=RESULTS / "batch.md")
    args = parser.parse_args()
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[name] = "1"  # this process' own (baseline) runs: one BLAS thread, as workers

    began = time.perf_counter()
    load_before = os.getloadavg()
    lines = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        scans = tmp / "scans"
        scans.mkdir()
        sizes = make_collection(scans, args.scans, args.vertices)
        paths = sorted(scans.glob("*.ply"))
        print(f"{len(paths)} scans, {min(sizes)}-{max(sizes)} vertices", file=sys.stderr)

        start = worker_start()
        baseline = in_process_detect(paths)
        with_thumbnails = in_process_detect(paths, thumbnails=True)
        cli = cli_detect(paths, tmp / "cli")
        one, rows = timed_batch([scans], tmp / "jobs1", jobs=1)
        two, _ = timed_batch([scans], tmp / "jobs2", jobs=2)
        on_dask, dask_rows = dask_batch(scans, tmp / "dask")
        quiet_dask, quiet_rows = dask_batch(scans, tmp / "dask_quiet", profiler=False)
        resumed, _ = timed_batch([scans], tmp / "jobs2", jobs=2)
        repair_paths = paths[:args.repair_scans]
        repair_one, _ = timed_batch(repair_paths, tmp / "repair", jobs=1, repair="rotate")
        same = [{k: v for k, v in r.items() if k != "seconds"} for r in rows] == \
            [{k: v for k, v in r.items() if k != "seconds"} for r in dask_rows] == \
            [{k: v for k, v in r.items() if k != "seconds"} for r in quiet_rows]
    load_after = os.getloadavg()

    n, m = len(paths), len(repair_paths)
    in_process = baseline

    def line(name, count, timer, cores, compared=""):
        per_cpu = 3600 * count / timer.cpu if timer.cpu > 0 else float("nan")
        per_wall = 3600 * count / timer.wall / cores if timer.wall > 0 else float("nan")
        return (f"| {name} | {count} | {timer.wall:.1f} | {timer.cpu:.1f} | {per_wall:.0f} | "
                f"{per_cpu:.0f} | {timer.load:.1f} | {compared} |")

    lines.append(line("detect only, jobs 1", n, one, 1))
    lines.append(line("detect only, jobs 2", n, two, 2, f"wall: {one.wall / two.wall:.2f}x "
                      "faster than jobs 1"))
    def against_pool(timer):
        return (f"wall {timer.wall / two.wall:.2f}x, CPU {timer.cpu / two.cpu:.2f}x jobs 2, "
                f"of which its scan processes {timer.scans_cpu / two.cpu:.2f}x (the rest: "
                "scheduler, nannies, Dask workers, client)")

    lines.append(line("detect only, Dask LocalCluster (2 workers x 1 thread)", n, on_dask, 2,
                      f"{against_pool(on_dask)}; summary {'equal' if same else 'DIFFERENT'}"))
    lines.append(line("detect only, the same, Dask worker profiler off", n, quiet_dask, 2,
                      against_pool(quiet_dask)))
    lines.append(line("resumed (all done), jobs 2", n, resumed, 2))
    lines.append(line("detect + rotate repair, jobs 1", m, repair_one, 1))
    def change(batch, baseline):
        return 100 * (batch / baseline - 1)

    over_wall, over_cpu = change(one.wall, in_process.wall), change(one.cpu, in_process.cpu)
    thumbnail_wall = change(with_thumbnails.wall, in_process.wall)
    thumbnail_cpu = change(with_thumbnails.cpu, in_process.cpu)
    # What remains once the one-off start and the thumbnails are set aside.
    layer_wall = change(one.wall - start.wall, with_thumbnails.wall)
    layer_cpu = change(one.cpu - start.cpu, with_thumbnails.cpu)
    cli_wall, cli_cpu = change(one.wall, cli.wall), change(one.cpu, cli.cpu)
    lines.append(line("baseline: read + detect in one process", n, in_process, 1,
                      f"batch jobs 1: {over_wall:+.1f} % wall, {over_cpu:+.1f} % CPU"))
    lines.append(line("baseline: read + detect + thumbnail PNG in one process", n,
                      with_thumbnails, 1, f"thumbnails: {thumbnail_wall:+.1f} % wall, "
                      f"{thumbnail_cpu:+.1f} % CPU over detection alone"))
    lines.append(line("baseline: one `python -m core detect` process per scan", n, cli, 1,
                      f"batch jobs 1: {cli_wall:+.1f} % wall, {cli_cpu:+.1f} % CPU"))
    overhead = (
        f"Overhead of the batch layer (`jobs 1` against the baselines, {n} scans): against "
        f"the same scans read and detected in one plain process that has already imported "
        f"numpy, scipy and libigl, the batch costs **{over_wall:+.1f} % wall, "
        f"{over_cpu:+.1f} % CPU** (goal < 5 %). Of that, {start.wall:.1f} s wall "
        f"({start.cpu:.1f} s CPU) is paid once per batch, starting its worker process and "
        f"importing what a scan needs (its share shrinks as the collection grows); drawing "
        f"the thumbnails, which the baseline does not, costs {thumbnail_wall:+.1f} % wall "
        f"({thumbnail_cpu:+.1f} % CPU); the rest, {layer_wall:+.1f} % wall "
        f"({layer_cpu:+.1f} % CPU) over detection with thumbnails in one process, is the "
        f"layer itself: handing scans to the worker and results back, writing the outputs, "
        f"records, summaries and report. Against what a user would script by hand, one "
        f"`python -m core "
        f"detect` process per scan (each starting Python and importing), the batch is "
        f"**{-cli_wall:.1f} % faster in wall time and {-cli_cpu:.1f} % cheaper in CPU**.")

    text = "\n".join([
        "# Batch throughput, scaling and overhead (core.batch.run_batch)",
        "",
        f"Machine: {machine()}, shared with other jobs: load average "
        f"{load_before[0]:.1f} before and {load_after[0]:.1f} after the run (on 2 cores, "
        "anything above about 1 is other work taking CPU from these runs); read the ratios "
        "between rows of this one run, not the absolute seconds. Command: "
        f"`python benchmarks/batch.py --scans {args.scans} --repair-scans {args.repair_scans} "
        f"--vertices {args.vertices}`.",
        "",
        f"Generated broken pots (jar, vase, bowl, bottle; one handle, a break, every other "
        f"one cut to 60 %; noise 0.05, random pose), {min(sizes)}-{max(sizes)} vertices. Every "
        "batch run writes the detect JSON, support .npy and thumbnail per scan and the "
        "summaries and report; workers have one BLAS thread each. Scans/hour/core: scans over "
        "wall time over the cores in use (jobs), and scans per CPU-hour (user + system time of "
        "the batch process and its workers), which other jobs on the machine do not inflate. "
        "Goals: >= 1000 scans/hour/core detect only; "
        "jobs 2 >= 1.8x jobs 1; Dask within 10 % of the process pool; batch overhead < 5 % "
        "over the in-process sum (the batch also draws a thumbnail and writes the report). "
        "Longest scans (largest files) go first. On Dask each task runs its scan in a scan "
        "process of the Dask worker (one BLAS thread, glibc's allocator defaults rather than "
        "the nanny's MALLOC_TRIM_THRESHOLD_, killable at --timeout); the cluster is started "
        "before the timing, and its CPU counts this process (client, scheduler, nannies), "
        "the Dask workers and their scan processes, read while they run. "
        f"The whole benchmark took {(time.perf_counter() - began) / 60:.1f} min.",
        "",
        "| run | scans | wall (s) | CPU (s) | scans/hour/core (wall) | scans/CPU-hour | "
        "load after | compared |",
        "|---|---|---|---|---|---|---|---|",
        *lines,
        "",
        overhead,
        "",
    ])
    write_result(args.out, text)
    print(text)


if __name__ == "__main__":
    main()
