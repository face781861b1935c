#!/usr/bin/env python3
"""Removes a photograph's own lens distortion, so that re-imaging it through a known camera
(`refine_starts --set photos-hd`) gives views whose true camera is the known one.

    python3 tests/data/straighten.py SOURCE OUT HFOV_DEG K1 K2 K3 P1 P2

The photograph is taken as seen through a camera with the given H-FOV, the principal point
at its centre and the Brown-Conrady coefficients K1..P2. Each pixel of OUT (the same size)
is the ideal pinhole view: its normalized point is distorted by the model (the forward
direction, in closed form) and SOURCE is sampled there bilinearly. Barrel coefficients
move every sample inwards, so OUT has no holes; for pincushion ones OUT's focal length is
the source's times the smallest zoom (found by bisection, printed) that keeps every
sample inside. Needs numpy and Pillow.
"""
import math
import sys

import numpy as np
from PIL import Image


def main():
    source, out, hfov = sys.argv[1], sys.argv[2], float(sys.argv[3])
    k1, k2, k3, p1, p2 = map(float, sys.argv[4:9])
    image = np.asarray(Image.open(source).convert("RGB")).astype(np.float64)
    h, w = image.shape[:2]
    f = 0.5 * w / math.tan(math.radians(0.5 * hfov))
    cx, cy = 0.5 * (w - 1), 0.5 * (h - 1)
    def samples(u, v, zoom):
        x, y = (u - cx) / (f * zoom), (v - cy) / (f * zoom)
        r2 = x * x + y * y
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return f * xd + cx, f * yd + cy

    def inside(zoom):
        # The border of OUT samples farthest out.
        edge_u = np.concatenate([np.arange(w), np.arange(w), np.zeros(h), np.full(h, w - 1)])
        edge_v = np.concatenate([np.zeros(w), np.full(w, h - 1), np.arange(h), np.arange(h)])
        su, sv = samples(edge_u, edge_v, zoom)
        return su.min() >= 0 and sv.min() >= 0 and su.max() <= w - 1 and sv.max() <= h - 1

    zoom = 1.0
    if not inside(zoom):
        lo, hi = 1.0, 2.0
        if not inside(hi):
            sys.exit("the camera samples outside the photograph even at a zoom of 2")
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if inside(mid) else (mid, hi)
        zoom = hi
    print(f"zoom {zoom:.6f}")
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    su, sv = samples(u, v, zoom)
    su, sv = np.clip(su, 0, w - 1.000001), np.clip(sv, 0, h - 1.000001)
    i, j = np.floor(su).astype(int), np.floor(sv).astype(int)
    a, b = (su - i)[..., None], (sv - j)[..., None]
    blended = (image[j, i] * (1 - a) * (1 - b) + image[j, i + 1] * a * (1 - b)
               + image[j + 1, i] * (1 - a) * b + image[j + 1, i + 1] * a * b)
    Image.fromarray(np.clip(blended + 0.5, 0, 255).astype(np.uint8)).save(out, quality=92)


if __name__ == "__main__":
    main()
