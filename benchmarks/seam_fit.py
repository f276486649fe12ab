"""The profile's fill fitted to the surface beside the break (`fit_to_surface`), on and off.

Auto and revolve mode move the fill they cut from the revolved profile to
meet the scan's surface beside the break (`core.seam_fit`). This script puts
side by side the rows of `benchmarks/completion.py` and
`benchmarks/real_repair.py` run with ``--fit-to-surface on`` and ``off`` on
the same cases (same seeds, the same code otherwise), and prints per damage
row E (the paper's eq. 6), the median share won back, how many cases the fit
raised or lowered by more than 0.001 and how many scored below their input,
for auto and revolve mode (rotate has no profile).

Run from the repository root::

    python benchmarks/completion.py --fit-to-surface on --rows-json on.json ...
    python benchmarks/completion.py --fit-to-surface off --rows-json off.json ...
    python benchmarks/seam_fit.py --on on.json --off off.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import command, machine, markdown_table, write_result  # noqa: E402
from benchmarks.completion import median, won_back  # noqa: E402

MODES = ("auto", "revolve")
# A change smaller than this is noise of the measure (E from 100000-400000 points).
MOVED = 0.001


def load_rows(paths):
    """Rows by (source, damage, case) from completion.py (a list) or real_repair.py files."""
    rows = {}
    for path in paths:
        data = json.loads(Path(path).read_text())
        if isinstance(data, dict):
            for r in data["rows"]:
                rows[("real scans", r["damage"], r["scan"])] = r
        else:
            for r in data:
                source = "generated, closed" if r["level"].startswith("fractured") else \
                    "generated, open"
                rows[(source, r["level"], f"{r['kind']} handles={r['handles']}")] = r
    return rows


def _measure_name(measure):
    """How a row key of E ("e", "e_stitched") reads in a header."""
    return "E stitched" if measure == "e_stitched" else "E"


def table(on, off, modes=MODES, measure="e", labels=("off", "on")):
    """The Markdown lines: one row per (source, damage) present in both sets.

    `measure` is the rows' key of the compared E ("e", or "e_stitched" for the
    stitched mesh); `labels` name the two sets in the headers.
    """
    shared = sorted(set(on) & set(off))
    name = _measure_name(measure)
    pair = " / ".join(labels)
    groups = {}
    for key in shared:
        groups.setdefault(key[:2], []).append(key)
    header = ["source", "damage", "cases", "E input"]
    for m in modes:
        header += [f"{name} {m} {pair}", f"won back {m} {pair}",
                   f"{m}: raised / lowered by > {MOVED}", f"{m} below input {pair}",
                   f"CPU s {m} {pair}"]
    lines = []
    for (source, damage), keys in groups.items():
        a, b = [off[k] for k in keys], [on[k] for k in keys]
        cells = [source, damage, str(len(keys)), f"{median([r['e_input'] for r in a]):.3f}"]
        for m in modes:
            e_off = [r[f"{measure}_{m}"] for r in a]
            e_on = [r[f"{measure}_{m}"] for r in b]
            w_off = [won_back(e, r["e_input"]) for e, r in zip(e_off, a, strict=True)]
            w_on = [won_back(e, r["e_input"]) for e, r in zip(e_on, b, strict=True)]
            up = sum(y - x > MOVED for x, y in zip(e_off, e_on, strict=True))
            down = sum(x - y > MOVED for x, y in zip(e_off, e_on, strict=True))
            below_off = sum(e < r["e_input"] for e, r in zip(e_off, a, strict=True))
            below_on = sum(e < r["e_input"] for e, r in zip(e_on, b, strict=True))
            cpu_off = median([r.get(f"cpu_{m}", float("nan")) for r in a])
            cpu_on = median([r.get(f"cpu_{m}", float("nan")) for r in b])
            cells += [f"{median(e_off):.3f} / {median(e_on):.3f}",
                      f"{median(w_off):.2f} / {median(w_on):.2f}", f"{up} / {down}",
                      f"{below_off} / {below_on}", f"{cpu_off:.1f} / {cpu_on:.1f}"]
        lines.append(cells)
    return markdown_table(header, lines), shared


def moved_cases(on, off, shared, modes=MODES, measure="e"):
    """One line per case and mode that the setting moved by more than 0.005, largest first."""
    moved = []
    for key in shared:
        for m in modes:
            before, after = off[key][f"{measure}_{m}"], on[key][f"{measure}_{m}"]
            if abs(after - before) > 0.005:
                below = " (below its input)" if after < on[key]["e_input"] else ""
                moved.append((abs(after - before), f"- {key[0]}, {key[1]}, {key[2]}, {m}: "
                                                   f"{before:.4f} -> {after:.4f}{below}"))
    return [line for _, line in sorted(moved, reverse=True)]


def comparison_text(on, off, modes, heading, moved_by, argv, script, legend="", measure="e",
                    labels=("off", "on")):
    """The Markdown report of rows `on` against rows `off` (as `load_rows` returns them).

    `moved_by` names what is compared in the summing sentence ("the fit");
    `legend` is an extra sentence after the description of the measure;
    `measure` and `labels` as in `table`.
    """
    lines, shared = table(on, off, modes, measure, labels)
    summed = {m: sum(on[k][f"{measure}_{m}"] - off[k][f"{measure}_{m}"] for k in shared)
              for m in modes}
    return "\n".join([
        f"# {heading}",
        "",
        f"Machine: {machine()}. Command: `{command(script, argv)}`.",
        "",
        "E from the rows' own points (completion.py: 400000 for open pots, 100000 for "
        "closed; real_repair.py: 200000). Medians per row; won back = (E_repair - E_input) "
        "/ (1 - E_input); CPU seconds of the repairing process per repair (median)."
        + (f" {legend}" if legend else ""),
        "",
        *lines,
        "",
        f"Summed over the {len(shared)} cases, {moved_by} moved "
        f"{_measure_name(measure)} by "
        + ", ".join(f"{summed[m]:+.3f} ({m})" for m in modes) + ".",
        "",
        "Cases moved by more than 0.005:",
        "",
        *(moved_cases(on, off, shared, modes, measure) or ["none"]),
        "",
    ])


def on_off_parser(doc, switch, result):
    """The command line of a comparison: --on and --off rows, --out (default `result`)."""
    parser = argparse.ArgumentParser(description=doc.split("\n")[0])
    for value in ("on", "off"):
        parser.add_argument(f"--{value}", type=Path, nargs="+", required=True,
                            help=f"rows made with {switch} {value}")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / result)
    return parser


def before_after_parser(doc, result):
    """The command line of a change's comparison: --before and --after rows, --out."""
    parser = argparse.ArgumentParser(description=doc.split("\n")[0])
    parser.add_argument("--before", type=Path, nargs="+", required=True,
                        help="rows made by the code before")
    parser.add_argument("--after", type=Path, nargs="+", required=True,
                        help="rows of the same cases made by the code after")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / result)
    return parser


def main(argv=None):
    args = on_off_parser(__doc__, "--fit-to-surface", "seam_fit.md").parse_args(argv)
    text = comparison_text(load_rows(args.on), load_rows(args.off), MODES,
                           "The profile's fill fitted to the surface beside the break: on and off",
                           "the fit", argv, "seam_fit.py")
    print(text)
    write_result(args.out, text)


if __name__ == "__main__":
    main()
