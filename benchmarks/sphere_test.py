"""The detection's sphere test on every input of the repair benchmarks: which it refuses.

`core.detect` refuses a surface as a sphere (every axis through its centre
fits) when the normal lines of `SPHERE_SHARE` of its area pass within
`SPHERE_SPREAD` of the diagonal of one point (`core.refine_axis.sphere_likeness`).
The statistic is read exactly as the detection reads it (the search surface,
its normals and support weights), without the rest of the detection, on

- every broken pot of `benchmarks/completion.py` (open and closed damages,
  both handle groups, its seeds),
- every broken scan of `benchmarks/real_repair.py` (all 40 scans, every
  damage, its seeds) and every intact scan,
- every cut and posed piece of `benchmarks/real_scans.py` (its levels and
  its harder conditions, its seeds) and of `benchmarks/axis_accuracy.py`
  (its 20 pots per level, mild and hard: noise 0.2, imperfection 0.01),
- icospheres with radial noise (which must stay refused),

and the verdict compared with the median test it replaced (half the area
within 0.01 of the diagonal).

Run from the repository root::

    python benchmarks/sphere_test.py        # about a minute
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

from benchmarks import axis_accuracy, completion, real_repair, real_scans  # noqa: E402
from benchmarks.common import command, machine, markdown_table, write_result  # noqa: E402
from core.detect import DEFAULT_SETTINGS, SPHERE_SHARE, SPHERE_SPREAD, AxisDetector  # noqa: E402
from core.refine_axis import sphere_likeness  # noqa: E402
from core.stitch import is_closed_manifold  # noqa: E402
from core.validate import validate_mesh  # noqa: E402
from devtools.synthetic import KINDS, Pot, make_pot  # noqa: E402

# The test before: half the area within this share of the diagonal.
MEDIAN_SPREAD = 0.01


def spreads(V, F):
    """(median spread, spread of SPHERE_SHARE of the area) as the detection reads them."""
    detector = AxisDetector(V, F)
    work = detector.search_surface(DEFAULT_SETTINGS.coarse_vertices)
    areas = work.support_helper(**DEFAULT_SETTINGS.support_options()).weights
    return tuple(sphere_likeness(work.V, work.normals, areas, scale=work.diag, share=share)[1]
                 for share in (0.5, SPHERE_SHARE))


def generated_cases():
    """(name, V, F) of every broken pot of completion.py, as its default run breaks them."""
    for handles in (0, 1):
        for kind in KINDS:
            pot = make_pot(kind, rng=100 * handles, n_vertices=50_000, handles=handles)
            for level in completion.DAMAGE:
                broken = completion.DAMAGE[level][1](pot, 1)
                yield f"{kind}, {handles} handle(s), {level}", broken.V, broken.F


def real_cases():
    """(name, V, F) of every intact scan and every broken scan of real_repair.py."""
    records = real_scans.load_index()[0]
    for si, record in enumerate(records):
        scan = real_scans.load_scan(record)
        yield f"{record['file']}, intact", scan.V, scan.F
        clean = validate_mesh(scan.V, scan.F)
        solid = Pot(V=clean.V, F=clean.F, axis=scan.axis,
                    handle=np.zeros(len(clean.V), dtype=bool), name=scan.name)
        for di, damage in enumerate(real_repair.DAMAGE):
            fractured = damage.startswith("fractured")
            if fractured and not is_closed_manifold(solid.F):
                continue
            try:
                broken = real_repair.DAMAGE[damage][1](solid if fractured else scan,
                                                        10 * si + di + 1)
            except ValueError:  # the damage left nothing usable (real_repair skips it too)
                continue
            yield f"{record['file']}, {damage}", broken.V, broken.F


def piece_cases():
    """(name, V, F) of the cut, posed pieces of real_scans.py and axis_accuracy.py (seed 0)."""
    for si, record in enumerate(real_scans.load_index()[0]):
        scan = real_scans.load_scan(record)
        for levels in (real_scans.LEVELS, real_scans.HARD):
            for li, level in enumerate(levels):
                if level == "handle quarter" and not record["handle"]:
                    continue
                try:
                    posed, _ = real_scans.make_case(scan, level,
                                                    np.random.default_rng([0, si, li]))
                except ValueError:  # the cut left nothing usable (real_scans.py skips it too)
                    continue
                label = level if isinstance(level, str) else f"{level:.0%}"
                yield f"{record['file']}, {label}", posed.V, posed.F
    for noise, imperfection in ((0.05, 0.0), (0.2, 0.01)):
        for li, level in enumerate(axis_accuracy.LEVELS):
            for i in range(20):
                pot, _ = axis_accuracy.make_case(level, np.random.default_rng([0, li, i]),
                                                 20_000, noise, imperfection)
                yield (f"axis_accuracy pot {i}, {level:.0%}, noise {noise:g}, "
                       f"imperfection {imperfection:g}"), pot.V, pot.F


def sphere_cases(rng=0):
    """(name, V, F) of icospheres with radial noise of a share of the radius."""
    rng = np.random.default_rng(rng)
    for subdivisions in (4, 5):
        for noise in (0.0, 0.002, 0.005, 0.01, 0.02):
            V, F = igl.icosahedron()
            for _ in range(subdivisions):
                V, F = igl.upsample(V, F)
            V = V / np.linalg.norm(V, axis=1)[:, None]
            V = V * (1.0 + noise * rng.standard_normal(len(V)))[:, None]
            yield f"icosphere {subdivisions}, noise {noise:g}", V, F


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" /
                        "sphere_test.md")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    groups = {"generated pots (completion.py)": generated_cases(),
              "real scans, intact and broken (real_repair.py)": real_cases(),
              "cut pieces (real_scans.py, axis_accuracy.py)": piece_cases(),
              "noisy icospheres": sphere_cases()}
    rows, changed = [], []
    for group, cases in groups.items():
        found = []
        for name, V, F in cases:
            median, share = spreads(V, F)
            before, after = median < MEDIAN_SPREAD, share < SPHERE_SPREAD
            found.append((median, share, before, after))
            if before != after:
                changed.append((group, name, median, share, before, after))
            print(f"{name:60s} median {median:.4f}  {SPHERE_SHARE:.0%} {share:.4f}  "
                  f"sphere before {before}, now {after}", flush=True)
        median, share, before, after = (np.array(c) for c in zip(*found, strict=True))
        rows.append([group, len(found), int(before.sum()), int(after.sum()),
                     int((before != after).sum()), f"{median.min():.4f}", f"{share.min():.4f}"])
    header = ["inputs", "cases", "refused before (median < 0.01)",
              f"refused now ({SPHERE_SHARE:.0%} < {SPHERE_SPREAD:g})", "verdict changed",
              "lowest median spread", f"lowest {SPHERE_SHARE:.0%} spread"]
    lines = [
        "# The sphere test on the repair benchmarks' inputs",
        "",
        f"Machine: {machine()}. Command: `{command('sphere_test.py')}`. "
        f"Wall time {(time.perf_counter() - start) / 60:.1f} min.",
        "",
        "Spreads are shares of the diagonal within which the normal lines of half (median) "
        f"or {SPHERE_SHARE:.0%} of the area pass one point, read as `core.detect` reads "
        "them; a verdict that did not change leaves the detection's answer as it was.",
        "",
        *markdown_table(header, rows),
        "",
        "Verdicts changed:" if changed else "No verdict changed.",
    ]
    lines += [f"- {group}: {name}, median {median:.4f}, {SPHERE_SHARE:.0%} {share:.4f}: "
              f"{'refused' if before else 'kept'} before, {'refused' if after else 'kept'} now"
              for group, name, median, share, before, after in changed]
    write_result(args.out, "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
