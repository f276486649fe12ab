"""The copies' blend with its outlier test (`outlier_factor`) and without (the paper's).

Auto and rotate mode blend each rotated copy onto the surface by non-rigid
ICP (`core.repair_rotate`); by default the blend drops matches farther than
`outlier_factor` times the median distance of the copy's first matches. This
script puts side by side the rows of `benchmarks/completion.py` and
`benchmarks/real_repair.py` run with ``--blend-outliers on`` and ``off`` on the
same cases (same seeds, the same code otherwise; with the test off the code
repairs as it did before the test, to the bit), and prints per damage row E
(the paper's eq. 6), the median share won back, how many cases the test raised
or lowered by more than 0.001 and how many scored below their input, for auto
and rotate mode (revolve has no copies).

Run from the repository root::

    python benchmarks/real_repair.py --blend-outliers on --rows-json on.json ...
    python benchmarks/real_repair.py --blend-outliers off --rows-json off.json ...
    python benchmarks/blend_outliers.py --on on.json --off off.json
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import write_result  # noqa: E402
from benchmarks.seam_fit import comparison_text, load_rows, on_off_parser  # noqa: E402

MODES = ("auto", "rotate")


def main(argv=None):
    parser = on_off_parser(__doc__, "--blend-outliers", "blend_outliers.md")
    parser.add_argument("--title", default="on the benchmark cases",
                        help="what the compared cases are, for the heading")
    args = parser.parse_args(argv)
    text = comparison_text(
        load_rows(args.on), load_rows(args.off), MODES,
        f"The copies' blend with and without its outlier test, {args.title}",
        "the outlier test", argv, "blend_outliers.py",
        legend="'off / on': without the outlier test (the paper's blend) / with it (the "
               "default).")
    print(text)
    write_result(args.out, text)


if __name__ == "__main__":
    main()
