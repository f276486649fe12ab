"""Write the bundled sample: a damaged jar with a handle, randomly posed, and its true axis.

Run from the repository root: ``python scripts/make_sample.py [--seed N] [--out DIR]``.
Writes ``broken_jar.ply`` (binary) and ``broken_jar.truth.json`` into ``samples/``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import igl
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.validate import validate_mesh  # noqa: E402
from devtools.synthetic import break_pot, cut_pot, make_pot, random_pose  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--out", type=Path, default=ROOT / "samples")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)

    intact = make_pot("jar", rng=rng, n_vertices=30000, handles=1, bumps=2, noise=0.05)
    area = igl.doublearea(intact.V, intact.F).sum()
    # Damage it until a piece remains that still shows most of the handle,
    # the case the sample is for.
    for _ in range(50):
        pot = break_pot(cut_pot(intact, keep=0.65, rng=rng), fragments=2, size=0.1, rng=rng)
        if pot.handle.sum() >= 0.8 * intact.handle.sum():
            break
    else:
        raise SystemExit("no damage kept the handle; try another --seed")
    kept = igl.doublearea(pot.V, pot.F).sum() / area
    # Millimetres, as scanners write them: a jar of 120-200 mm.
    pot = random_pose(pot, rng=rng, scale=(120.0, 200.0), shift=0.5)
    mesh = validate_mesh(pot.V, pot.F)
    if mesh.notes and any("degenerate" in n or "duplicate" in n for n in mesh.notes):
        raise SystemExit(f"the sample failed validation: {mesh.notes}")

    args.out.mkdir(parents=True, exist_ok=True)
    mesh_path = args.out / "broken_jar.ply"
    igl.write_triangle_mesh(str(mesh_path), pot.V, pot.F, igl.FileEncoding.Binary)
    truth = {
        "axis": pot.axis.to_dict(),
        "description": pot.name,
        "seed": args.seed,
        "vertices": len(pot.V),
        "faces": len(pot.F),
        "handle_vertices": int(pot.handle.sum()),
        "remaining_area_fraction": round(float(kept), 3),
        "units": "millimetres",
    }
    (args.out / "broken_jar.truth.json").write_text(json.dumps(truth, indent=2) + "\n")
    print(f"wrote {mesh_path.name}: {len(pot.V)} vertices, {kept:.0%} of the surface remains")


if __name__ == "__main__":
    main()
