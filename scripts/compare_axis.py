"""Print how far a detected axis (JSON from `python -m core detect`) lies from a known one."""

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.axis import Axis


def main(found_path, truth_path):
    found = json.loads(Path(found_path).read_text())
    truth_doc = json.loads(Path(truth_path).read_text())
    truth = Axis.from_dict(truth_doc["axis"])
    if found["axis"] is None:
        print(f"no axis found: {found['reason']}")
        return 1
    axis = Axis.from_dict(found["axis"])
    # Offsets are measured at the point of the found axis, which sits near the object.
    offset = axis.offset_to(truth, axis.point)
    print(f"axis direction {np.round(axis.direction, 4).tolist()}, "
          f"point {np.round(axis.point, 2).tolist()}, confidence {found['confidence']:.2f}")
    print(f"error against the truth: {axis.angle_to(truth):.3f} degrees, "
          f"offset {offset:.3f} {truth_doc.get('units', 'units')}; "
          f"support covers {100 * found['support']['fraction']:.0f} % of the surface; "
          f"{sum(found['timings'].values()):.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:3]))
