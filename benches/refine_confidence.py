#!/usr/bin/env python3
"""Does the refinement's reported uncertainty predict its error?

Reads the JSON of `refine_starts --json` on stdin and prints, as a Markdown table, the
images binned by the `expected_error` the refinement reported (a fraction of the width,
at the image corners), with the actual worst line error of the returned camera's error map
(the paper's metric for one image), for the refined images and for those where the first
estimate stood.

    cargo run --release --features onnx --example refine_starts -- --count 24 --seed 3 --json \\
        | python3 benches/refine_confidence.py
"""

import json
import statistics
import sys

BINS = [0.0, 0.0025, 0.005, 0.01, 0.02, 0.04, float("inf")]


def label(lo, hi):
    return f"{lo:g}-{hi:g}" if hi != float("inf") else f"≥ {lo:g}"


def main():
    report = json.load(sys.stdin)
    rows = []
    for per_set in report.values():
        for start, per_start in per_set.items():
            # The set's other entries (its best fixed guess) have no images.
            rows.extend(dict(r, start=start) for r in per_start.get("images", []))
    starts = sorted({r["start"] for r in rows})
    print("| start | expected error | outcome | images | median expected | median actual | actual ≤ 2 × expected |")
    print("|---|---|---|---:|---:|---:|---:|")
    for start in starts:
        for refined in (True, False):
            for lo, hi in zip(BINS, BINS[1:]):
                group = [
                    r
                    for r in rows
                    if r["start"] == start
                    and (r["outcome"] == "refined") == refined
                    and lo <= r["expected_error"] < hi
                ]
                if not group:
                    continue
                expected = [r["expected_error"] for r in group]
                actual = [r["worst_line_error"] for r in group]
                within = sum(a <= 2 * e for a, e in zip(actual, expected)) / len(group)
                print(
                    f"| {start} | {label(lo, hi)} "
                    f"| {'refined' if refined else 'first estimate stands'} "
                    f"| {len(group)} | {statistics.median(expected):.4f} "
                    f"| {statistics.median(actual):.4f} | {within:.0%} |"
                )


if __name__ == "__main__":
    main()
