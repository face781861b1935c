#!/usr/bin/env python3
"""Writes tests/golden/maps.csv: OpenCV's undistortion maps, sampled; and optimal.csv, its
getOptimalNewCameraMatrix for the same cameras at alpha 0, 0.5 and 1.

For each camera, cv2.initUndistortRectifyMap(K, D, R, newK, (1920, 1080), ...) as CV_32FC1
and as CV_16SC2 + CV_16UC1, sampled every 40th pixel of each row and column (and the last
ones). Each row: camera id, u, v, map_x, map_y (float map), x, y, frac (fixed-point map).
The cameras are listed in tests/golden/maps_cameras.csv with their newK and R.

    pip install opencv-python-headless numpy
    python3 tests/golden/make_maps.py
"""
import csv
import math
import pathlib

import cv2
import numpy as np

W, H = 1920, 1080
STEP = 40


def rotation(rx, ry, rz):
    r, _ = cv2.Rodrigues(np.array([rx, ry, rz], dtype=np.float64))
    return r


CAMERAS = [
    # K (fx, fy, cx, cy), D (k1, k2, k3, p1, p2), newK (fx, fy, cx, cy) or None, R or None
    ((1000.0, 1000.0, 959.5, 539.5), (-0.25, 0.08, -0.01, 0.0, 0.0), None, None),
    ((1100.0, 1090.0, 970.2, 531.7), (-0.12, 0.03, 0.0, 0.0012, -0.0008), (900.0, 900.0, 959.5, 539.5), None),
    ((1000.0, 1000.0, 959.5, 539.5), (0.08, -0.02, 0.004, -0.0005, 0.0003), (1050.0, 1040.0, 950.0, 545.0),
     rotation(0.01, -0.02, 0.005)),
]


def main() -> None:
    here = pathlib.Path(__file__).parent
    us = list(range(0, W, STEP)) + [W - 1]
    vs = list(range(0, H, STEP)) + [H - 1]
    with (here / "maps_cameras.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["id", "fx", "fy", "cx", "cy", "k1", "k2", "k3", "p1", "p2", "new_fx", "new_fy", "new_cx",
                    "new_cy"] + [f"r{i}{j}" for i in range(3) for j in range(3)])
        for i, (k, d, new, r) in enumerate(CAMERAS):
            new = new or k
            r = np.eye(3) if r is None else r
            w.writerow([i, *map(repr, k), *map(repr, d), *map(repr, new)] + [repr(float(x)) for x in r.ravel()])
    with (here / "maps.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["id", "u", "v", "map_x", "map_y", "x", "y", "frac"])
        for i, (k, d, new, r) in enumerate(CAMERAS):
            kk = np.array([[k[0], 0, k[2]], [0, k[1], k[3]], [0, 0, 1]])
            dd = np.array([d[0], d[1], d[3], d[4], d[2]])
            nk = None if new is None else np.array([[new[0], 0, new[2]], [0, new[1], new[3]], [0, 0, 1]])
            mx, my = cv2.initUndistortRectifyMap(kk, dd, r, nk if nk is not None else kk, (W, H), cv2.CV_32FC1)
            m1, m2 = cv2.initUndistortRectifyMap(kk, dd, r, nk if nk is not None else kk, (W, H), cv2.CV_16SC2)
            for v in vs:
                for u in us:
                    w.writerow([i, u, v, repr(float(mx[v, u])), repr(float(my[v, u])), int(m1[v, u, 0]),
                                int(m1[v, u, 1]), int(m2[v, u])])
    with (here / "optimal.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["id", "alpha", "fx", "fy", "cx", "cy", "roi_x", "roi_y", "roi_w", "roi_h"])
        for i, (k, d, _, _) in enumerate(CAMERAS):
            kk = np.array([[k[0], 0, k[2]], [0, k[1], k[3]], [0, 0, 1]])
            dd = np.array([d[0], d[1], d[3], d[4], d[2]])
            for alpha in (0.0, 0.5, 1.0):
                m, roi = cv2.getOptimalNewCameraMatrix(kk, dd, (W, H), alpha, (W, H))
                w.writerow([i, alpha, *(repr(float(m[a, b])) for a, b in ((0, 0), (1, 1), (0, 2), (1, 2))), *roi])
    print(f"wrote maps.csv, maps_cameras.csv and optimal.csv with OpenCV {cv2.__version__}")


if __name__ == "__main__":
    main()
