"""CPU seconds of an auto repair with its stitching and piece, this tree against a git ref.

The slowest pots of `benchmarks/completion.py` (the same pots, damage and
seeds, about 50k vertices before the damage) are repaired as the benchmark
and Blender do, ``repair(V, F, axis, mask, mode="auto", stitch="auto",
want_piece=True)``, about the axis and support `core.detect.detect_axis`
finds on the broken pot (found once, by this tree, and given to both runs).
Each repair runs in a fresh process, once with the code of this tree and
once with that of `--before` (exported by ``git archive``), one after the
other in the same run; the seconds are the repairing process's CPU time.
Both results are scored by this tree's completion measure (eq. 6) against
the intact pot: E of the repaired mesh, of the stitched mesh, and the
piece's IoU with what was knocked out.

Run from the repository root::

    OMP_NUM_THREADS=1 python benchmarks/auto_speed.py [--before main] [--cases 0 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

# (kind, handles, damage of benchmarks/completion.py): its slowest auto repairs of open pots,
# then of closed ones (stitched by the exact union).
CASES = [
    ("bottle", 0, "base + foot sherd"),
    ("jar", 1, "base + foot sherd"),
    ("bottle", 1, "base + foot sherd"),
    ("bowl", 0, "severe"),
    ("bowl", 1, "severe"),
    ("bottle", 0, "neck + lip sherd"),
    ("bottle", 1, "neck + lip sherd"),
    ("bowl", 1, "fractured severe"),
    ("bowl", 1, "fractured worn"),
    ("jar", 1, "fractured worn"),
    ("bowl", 0, "fractured worn"),
]
TARGET_SECONDS = 15.0  # per auto repair at about 50k, stitching and piece included (issue 11)


def run_child(tree, job, out):
    """In this process: import `core` from `tree`, repair the job's pot, save meshes and CPU s."""
    sys.path.insert(0, str(tree))
    from core.axis import Axis
    from core.repair import repair

    data = np.load(job)
    axis = Axis(data["direction"], data["point"])
    start = time.process_time()
    result = repair(data["V"], data["F"], axis, data["mask"], mode="auto", stitch="auto",
                    want_piece=True, rng=1)
    seconds = time.process_time() - start
    stitched = result.stitched or result.repaired
    np.savez(out, seconds=seconds, RV=result.repaired[0], RF=result.repaired[1],
             SV=stitched[0], SF=stitched[1], PV=result.piece[0], PF=result.piece[1],
             timings=json.dumps(result.timings))


def _export(ref, into):
    """The files of git `ref` under the directory `into` (a path string)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", ref],
                             check=True, capture_output=True).stdout
    with tempfile.TemporaryFile() as tar_file:
        tar_file.write(archive)
        tar_file.seek(0)
        with tarfile.open(fileobj=tar_file) as tar:
            tar.extractall(into, filter="data")


def _repaired_in(tree, job, workdir, label):
    """Run `run_child` in a fresh process on `tree`: the saved arrays."""
    out = Path(workdir) / f"{label}.npz"
    subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", str(tree),
                    str(job), str(out)], check=True, cwd=str(tree))
    return dict(np.load(out))


def _scores(reference, broken, saved):
    """E of the repaired and the stitched mesh, and the piece's IoU with what is missing."""
    from core.completion import occupancy

    missing = reference.inside & ~occupancy(broken.V, broken.F, reference.points)
    piece = occupancy(saved["PV"], saved["PF"], reference.points)
    iou = float((missing & piece).sum() / max((missing | piece).sum(), 1))
    return (reference.score(saved["RV"], saved["RF"]), reference.score(saved["SV"], saved["SF"]),
            iou)


def run_case(case, before_tree, workdir, n_points):
    """One table row: the case's pot repaired by both trees, seconds and scores."""
    from benchmarks.completion import DAMAGE, detected_axis
    from core.completion import CompletionReference
    from devtools.synthetic import make_pot

    kind, handles, level = case
    pot = make_pot(kind, rng=100 * handles, n_vertices=50_000, handles=handles)
    broken = DAMAGE[level][1](pot, 1)
    axis, mask = detected_axis(broken, 1)
    if axis is None:
        return None
    job = Path(workdir) / "job.npz"
    np.savez(job, V=broken.V, F=broken.F, direction=axis.direction, point=axis.point,
             mask=mask)
    reference = CompletionReference(pot.V, pot.F, n_points=n_points, rng=1)
    row = {"case": f"{kind}, {handles} handle{'s' if handles != 1 else ''}, {level}",
           "vertices": len(broken.V)}
    for label, tree in (("before", before_tree), ("after", ROOT)):
        saved = _repaired_in(tree, job, workdir, label)
        timings = json.loads(str(saved["timings"]))
        row[label] = {"seconds": float(saved["seconds"]), "stitch": timings.get("stitch"),
                      "scores": _scores(reference, broken, saved)}
        print(case, label, row[label], flush=True)
    return row


def table(rows, ref, argv):
    from benchmarks.common import command, machine

    lines = [
        "# Auto repair: CPU seconds, before and after (core.repair.repair)",
        "",
        f"Machine: {machine()}. Command: `{command('auto_speed.py', argv)}`.",
        "",
        "The slowest pots of `benchmarks/completion.py` (same pots, damage and seeds), "
        "repaired with `mode=\"auto\", stitch=\"auto\", want_piece=True` about the detected "
        f"axis, by the code of `{ref}` (before) and of this tree (after), each in a fresh "
        "process in the same run. Seconds: CPU of the whole repair, stitching and missing "
        "piece included. E: completion measure of the repaired mesh (input plus fill) and "
        "of the stitched mesh; piece IoU: against the intact pot minus the broken one.",
        "",
        "| pot | vertices | CPU s before | CPU s after | after / before | E before | E after "
        "| E stitched before | E stitched after | piece IoU before | piece IoU after |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        b, a = row["before"], row["after"]
        lines.append(
            f"| {row['case']} | {row['vertices']} | {b['seconds']:.1f} | {a['seconds']:.1f} | "
            f"{a['seconds'] / b['seconds']:.2f} | {b['scores'][0]:.4f} | {a['scores'][0]:.4f} | "
            f"{b['scores'][1]:.4f} | {a['scores'][1]:.4f} | {b['scores'][2]:.3f} | "
            f"{a['scores'][2]:.3f} |")
    after = [r["after"]["seconds"] for r in rows]
    before = [r["before"]["seconds"] for r in rows]
    worst_e = max(abs(r["after"]["scores"][k] - r["before"]["scores"][k])
                  for r in rows for k in (0, 1))
    verdict = "met" if max(after) <= TARGET_SECONDS else "missed"
    lines += ["", f"Slowest auto repair: {max(before):.1f} s before, {max(after):.1f} s after "
              f"(target {TARGET_SECONDS:.0f} s CPU: {verdict}); largest change of E or E "
              f"stitched: {worst_e:.4f}."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", default="main", help="git ref of the code to compare with")
    parser.add_argument("--cases", type=int, nargs="*", default=list(range(len(CASES))),
                        help=f"indices into the case list (0-{len(CASES) - 1})")
    parser.add_argument("--points", type=int, default=200_000,
                        help="stratified points for the completion measure")
    parser.add_argument("--out", type=Path, default=None,
                        help="default: benchmarks/results/auto_speed.md")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        run_child(*args.child)
        return
    sys.path.insert(0, str(ROOT))
    from benchmarks.common import RESULTS, write_result

    os.environ.setdefault("OMP_NUM_THREADS", "1")
    with tempfile.TemporaryDirectory() as workdir:
        before_tree = Path(workdir) / "before"
        _export(args.before, before_tree)
        rows = [run_case(CASES[i], before_tree, workdir, args.points) for i in args.cases]
    rows = [r for r in rows if r is not None]
    text = table(rows, args.before, argv if argv is not None else sys.argv[1:])
    print(text)
    write_result(args.out or RESULTS / "auto_speed.md", text)


if __name__ == "__main__":
    main()
