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

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import command, machine, write_result  # noqa: E402
from benchmarks.seam_fit import load_rows, moved_cases, table  # noqa: E402

MODES = ("auto", "rotate")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--on", type=Path, nargs="+", required=True,
                        help="rows made with --blend-outliers on (or the default)")
    parser.add_argument("--off", type=Path, nargs="+", required=True,
                        help="rows made with --blend-outliers off")
    parser.add_argument("--title", default="on the benchmark cases",
                        help="what the compared cases are, for the heading")
    parser.add_argument("--out", type=Path,
                        default=ROOT / "benchmarks" / "results" / "blend_outliers.md")
    args = parser.parse_args(argv)
    on, off = load_rows(args.on), load_rows(args.off)
    lines, shared = table(on, off, MODES)
    summed = {m: sum(on[k][f"e_{m}"] - off[k][f"e_{m}"] for k in shared) for m in MODES}
    text = "\n".join([
        f"# The copies' blend with and without its outlier test, {args.title}",
        "",
        f"Machine: {machine()}. Command: `{command('blend_outliers.py', argv)}`.",
        "",
        "E from the rows' own points (completion.py: 400000 for open pots, 100000 for "
        "closed; real_repair.py: 200000). Medians per row; won back = (E_repair - E_input) "
        "/ (1 - E_input); CPU seconds of the repairing process per repair (median). 'off / "
        "on': without the outlier test (the paper's blend) / with it (the default).",
        "",
        *lines,
        "",
        f"Summed over the {len(shared)} cases, the outlier test moved E by "
        + ", ".join(f"{summed[m]:+.3f} ({m})" for m in MODES) + ".",
        "",
        "Cases moved by more than 0.005:",
        "",
        *(moved_cases(on, off, shared, MODES) or ["none"]),
        "",
    ])
    print(text)
    write_result(args.out, text)


if __name__ == "__main__":
    main()
