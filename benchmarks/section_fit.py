"""The profile's fill before and after it took the sections' measured shift and scale.

Auto and revolve mode fit the fill they cut from the revolved profile to the
scan's surface (`core.seam_fit`). Before, only the offsets measured around
the fill were carried across it; now the offsets measured wherever the scan
covers the revolved solid first fit each cross-section's shift off the axis
and scale about it, linear in height (`SectionDeformation`), which the fill
takes at its own height and angle. This script sets rows of
`benchmarks/completion.py` and `benchmarks/real_repair.py` made by the code
before (`--before`) beside rows of the same cases made after (`--after`), and
prints per damage row E (the paper's eq. 6), the median share won back, how
many cases moved by more than 0.001 and how many scored below their input,
for auto and revolve mode (rotate has no profile, and its E is the same to
the bit).

Run from the repository root::

    python benchmarks/section_fit.py --before old_rows.json --after new_rows.json
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import write_result  # noqa: E402
from benchmarks.seam_fit import (  # noqa: E402
    MODES,
    before_after_parser,
    comparison_text,
    load_rows,
)


def main(argv=None):
    args = before_after_parser(__doc__, "section_fit.md").parse_args(argv)
    text = comparison_text(
        load_rows(args.after), load_rows(args.before), MODES,
        "The profile's fill: carried from around it alone, and with the sections' shift and "
        "scale", "the sections' fit", argv, "section_fit.py", labels=("before", "after"),
        legend="'before / after': offsets carried across the fill from around it alone / "
               "the sections' shift and scale first, then what they leave around the fill.")
    print(text)
    write_result(args.out, text)


if __name__ == "__main__":
    main()
