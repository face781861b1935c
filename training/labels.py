"""The label lines of `examples/generate.rs` as training reads them.

Each line is one JSON object: the camera file of `brown_conrady::io::CameraRecord`
(`width`, `height`, `fx`, `fy`, `cx`, `cy`, `k1`, `k2`, `k3`, `p1`, `p2`; `hfov_deg` for
people) with `index`, `file` and `split` beside it. As in the Rust reader, the size and the
intrinsics are required, an absent coefficient is 0, and the H-FOV comes from `fx`.

    python3 training/labels.py LABELS.jsonl

prints each line's network targets as a JSON array (the test that Rust and Python read
one record format runs it). No dependency beyond the standard library.
"""

import json
import math
import sys

# The network's outputs, in order (brown_conrady::parameters::PARAMETER_NAMES).
OUTPUT_ORDER = ["hfov_rad", "k1", "k2", "k3", "p1", "p2", "cx_over_width", "cy_over_height"]
REQUIRED = ["width", "height", "fx", "fy", "cx", "cy"]
COEFFICIENTS = ["k1", "k2", "k3", "p1", "p2"]


def targets_of(label: dict) -> list:
    """The eight network targets of one label, in OUTPUT_ORDER."""
    missing = [k for k in REQUIRED if k not in label]
    if missing:
        raise KeyError(f"label without {', '.join(missing)}")
    width, height = label["width"], label["height"]
    if not (isinstance(width, int) and isinstance(height, int) and width > 0 and height > 0):
        raise ValueError(f"width and height must be positive integers, got {width} x {height}")
    hfov = 2.0 * math.atan(0.5 * width / label["fx"])
    return ([hfov] + [float(label.get(k, 0.0)) for k in COEFFICIENTS]
            + [label["cx"] / width, label["cy"] / height])


def read_labels(path: str):
    """The labels of a `labels.jsonl` file, one dict per line."""
    with open(path) as f:
        for line in f:
            if line.strip():
                yield json.loads(line)


if __name__ == "__main__":
    for label in read_labels(sys.argv[1]):
        print(json.dumps(targets_of(label)))
