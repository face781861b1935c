#!/usr/bin/env python3
"""Plumb-line refinement of a 1920x1080 photo beside OpenCV, in the same run.

Runs `cargo bench --features onnx --bench refine` (the whole refinement, one thread: edges,
chains, straight pieces, Levenberg-Marquardt) and the edge stage alone (the ignored test
`edge_stage_timing`, best of 15 on the same rendered street) and the curve stage (edges, frame,
thin ridges and chains: the ignored test `curve_stage_timing`), then times OpenCV's Gaussian
blur + Canny (one thread) on that street. OpenCV has no plumb-line calibration, so Canny
is the yardstick: the first stage any edge-based refinement needs. Prints milliseconds and
the ratio (OpenCV time / ours: > 1 means ours is faster).

    pip install opencv-python-headless
    python3 benches/compare_refine.py            # add --skip-cargo to reuse the last run
"""
import json
import re
import subprocess
import sys

import cv2

from compare_opencv import ROOT, best_of, criterion_seconds

PHOTO = ROOT / "target" / "refine-bench-1920x1080.png"


def main():
    if "--skip-cargo" not in sys.argv:
        subprocess.run(["cargo", "bench", "--features", "onnx", "--bench", "refine"],
                       cwd=ROOT, check=True)
    ours = criterion_seconds("refine", "refine_1920x1080")
    test = subprocess.run(["cargo", "test", "--release", "--all-features", "--lib",
                           "edge_stage_timing", "--", "--ignored", "--nocapture"],
                          cwd=ROOT, check=True, capture_output=True, text=True)
    edges = float(re.search(r"edges ([0-9.]+) ms", test.stdout).group(1)) / 1e3
    test = subprocess.run(["cargo", "test", "--release", "--all-features", "--lib",
                           "curve_stage_timing", "--", "--ignored", "--nocapture"],
                          cwd=ROOT, check=True, capture_output=True, text=True)
    curves = float(re.search(r"curves ([0-9.]+) ms", test.stdout).group(1)) / 1e3
    cv2.setNumThreads(1)
    gray = cv2.cvtColor(cv2.imread(str(PHOTO)), cv2.COLOR_BGR2GRAY)
    canny = best_of(lambda: cv2.Canny(cv2.GaussianBlur(gray, (7, 7), 1.0), 20, 40,
                                      L2gradient=True), repeats=20)
    name = "refine 1920x1080 (ours, whole) vs cv2 GaussianBlur + Canny (edges only)"
    print(f"{name:<75} {ours * 1e3:8.2f} ms vs {canny * 1e3:8.2f} ms  ratio {canny / ours:5.2f}")
    name = "edge stage 1920x1080 (ours) vs cv2 GaussianBlur + Canny"
    print(f"{name:<75} {edges * 1e3:8.2f} ms vs {canny * 1e3:8.2f} ms  ratio {canny / edges:5.2f}")
    name = "curve stage 1920x1080 (ours: edges, frame, ridges, chains) vs cv2 blur + Canny"
    print(f"{name:<75} {curves * 1e3:8.2f} ms vs {canny * 1e3:8.2f} ms  ratio {canny / curves:5.2f}")
    print(json.dumps({"refine_ms": ours * 1e3, "edges_ms": edges * 1e3, "curves_ms": curves * 1e3,
                      "opencv_canny_ms": canny * 1e3}))


if __name__ == "__main__":
    main()
