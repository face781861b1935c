#!/usr/bin/env python3
"""Writes tests/golden/forward.csv: the forward model as OpenCV computes it.

Each row is one camera and one normalized ideal point (x, y) handed to cv2.projectPoints as
the 3-D point (x, y, 1) with the camera at the origin, and the distorted pixel (u, v) OpenCV
returns. The Rust test evaluates the same camera and point and compares.

    pip install opencv-python-headless numpy
    python3 tests/golden/make_golden.py
"""
import csv
import pathlib

import cv2
import numpy as np

CAMERAS = [
    # fx, fy, cx, cy, k1, k2, k3, p1, p2
    (1000.0, 1000.0, 959.5, 539.5, -0.25, 0.08, -0.01, 0.0, 0.0),  # barrel
    (800.0, 790.0, 640.3, 355.8, 0.15, 0.02, 0.001, 0.0, 0.0),  # pincushion
    (1200.0, 1180.0, 970.0, 530.0, -0.12, 0.03, 0.0, 0.0012, -0.0008),  # with tangential
    (350.0, 350.0, 320.0, 240.0, -0.35, 0.12, -0.02, -0.002, 0.003),  # wide angle
    (2500.0, 2500.0, 2047.5, 1535.5, 0.05, -0.2, 0.4, 0.0005, 0.0004),  # long lens, k3
    (600.0, 600.0, 300.0, 200.0, 0.0, 0.0, 0.0, 0.0, 0.0),  # pinhole
]
POINTS_PER_CAMERA = 120
SEED = 20261213


def main() -> None:
    rng = np.random.default_rng(SEED)
    out = pathlib.Path(__file__).with_name("forward.csv")
    with out.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["fx", "fy", "cx", "cy", "k1", "k2", "k3", "p1", "p2", "x", "y", "u", "v"])
        for cam in CAMERAS:
            fx, fy, cx, cy, k1, k2, k3, p1, p2 = cam
            # Normalized points spanning a 1.2x-oversized image around the principal point.
            x = rng.uniform(-1.2 * cx / fx, 1.2 * cx / fx, POINTS_PER_CAMERA)
            y = rng.uniform(-1.2 * cy / fy, 1.2 * cy / fy, POINTS_PER_CAMERA)
            obj = np.stack([x, y, np.ones_like(x)], axis=1).reshape(-1, 1, 3)
            k = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]], dtype=np.float64)
            d = np.array([k1, k2, p1, p2, k3], dtype=np.float64)
            img, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), k, d)
            for (xi, yi), (u, v) in zip(zip(x, y), img.reshape(-1, 2)):
                w.writerow([repr(float(c)) for c in (*cam, xi, yi, u, v)])
    print(f"wrote {out} with OpenCV {cv2.__version__}")


if __name__ == "__main__":
    main()
