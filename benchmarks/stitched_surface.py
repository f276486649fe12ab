"""The stitched mesh before and after its voxelised surface followed the mesh it samples.

A closed input is stitched by an exact union with the part its fill adds, and
a non-manifold one on voxels (`core.stitch`). That part's surface was the
marching-cubes surface of a blurred voxel grid, which stands inside the fill
and thins a wall a few voxels thick; it now follows the signed distance to
the original and its fill, and the voxels off the surface are read where an
open fill leaves inside and outside to meet in air. This script sets rows of
`benchmarks/completion.py` and `benchmarks/real_repair.py` made by the code
before (`--before`) beside rows of the same cases made after (`--after`), and
prints per damage row the stitched mesh's E (the paper's eq. 6), the median
share won back, how many cases moved by more than 0.001 and how many scored
below their input, for every mode. The unstitched repairs are the same to
the bit (the change is in the stitching alone).

Run from the repository root::

    python benchmarks/stitched_surface.py --before old_rows.json --after new_rows.json
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import write_result  # noqa: E402
from benchmarks.seam_fit import before_after_parser, comparison_text, load_rows  # noqa: E402
from core.repair import MODES  # noqa: E402


def main(argv=None):
    args = before_after_parser(__doc__, "stitched_surface.md").parse_args(argv)
    text = comparison_text(
        load_rows(args.after), load_rows(args.before), MODES,
        "The stitched mesh: a blurred voxel surface against one that follows the mesh",
        "following the mesh", argv, "stitched_surface.py", measure="e_stitched",
        labels=("before", "after"),
        legend="'before / after': the union's added part surfaced from the blurred voxel "
               "grid / from the signed distance to the original and its fill.")
    print(text)
    write_result(args.out, text)


if __name__ == "__main__":
    main()
