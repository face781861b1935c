#!/usr/bin/env python3
"""This crate's throughput beside OpenCV's, on the same machine in the same run.

Runs `cargo bench --bench points` and `cargo bench --bench maps` (criterion; one thread),
then times OpenCV on the same cameras: points (1M over a 1920x1080 image, the very same
SplitMix64 stream as benches/points.rs, re-implemented here), map generation and remap of
an RGB frame at 1920x1080. Prints the ratios (ours / OpenCV in throughput, > 1 is faster).

With `--kornia` it also runs benches/kornia (kornia-rs, the Rust peer, on the same camera,
frame and maps; its own crate, built into target/kornia) and adds its times as a column.

    pip install opencv-python-headless numpy
    python3 benches/compare_opencv.py            # add --skip-cargo to reuse the last run
    python3 benches/compare_opencv.py --kornia   # with kornia-rs beside OpenCV
"""
import json
import os
import math
import pathlib
import subprocess
import sys
import time

import cv2
import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
POINTS = 1_000_000
W, H = 1920, 1080
# The camera of benches/points.rs: 90 degree H-FOV, and its two lenses (k1, k2, k3, p1, p2).
F = (W / 2) / math.tan(math.radians(45.0))
CX, CY = 959.5, 539.5
LENSES = {
    "strong": (-0.28, 0.09, -0.012, 0.0007, -0.0004),
    "moderate": (-0.08, 0.012, 0.0, 0.0003, -0.0002),
}
K = np.array([[F, 0, CX], [0, F, CY], [0, 0, 1]], dtype=np.float64)


def opencv_coefficients(lens):
    k1, k2, k3, p1, p2 = LENSES[lens]
    return np.array([k1, k2, p1, p2, k3], dtype=np.float64)
MASK = (1 << 64) - 1


def splitmix64(seed, count):
    """The generator of src/sampler.rs, vectorized: uniform [0, 1) with 53 bits."""
    state = (np.arange(1, count + 1, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)) + np.uint64(seed)
    z = state
    with np.errstate(over="ignore"):
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


def bench_pixels():
    u = splitmix64(1, 2 * POINTS)
    return np.stack([u[0::2] * (W - 1), u[1::2] * (H - 1)], axis=1)


def best_of(fn, repeats=5):
    """The fastest of `repeats` calls (benches/compare_estimator.py and compare_refine.py)."""
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def median_of(fn, repeats=11):
    """The median time of `repeats` calls: the statistic read from criterion too
    (`criterion_seconds`), so that both sides of a ratio are measured alike on a machine
    whose speed drifts."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def distort(ideal, d):
    x = (ideal[:, 0] - CX) / F
    y = (ideal[:, 1] - CY) / F
    obj = np.stack([x, y, np.ones_like(x)], axis=1).reshape(-1, 1, 3)
    out, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), K, d)
    return out.reshape(-1, 2)


def criterion_seconds(group, name):
    path = ROOT / "target" / "criterion" / group / name / "new" / "estimates.json"
    return json.loads(path.read_text())["median"]["point_estimate"] * 1e-9


def main():
    if "--skip-cargo" not in sys.argv:
        subprocess.run(["cargo", "bench", "--bench", "points"], cwd=ROOT, check=True)
        subprocess.run(["cargo", "bench", "--bench", "maps"], cwd=ROOT, check=True)
    cv2.setNumThreads(1)
    ideal = bench_pixels()
    obj_x = (ideal[:, 0] - CX) / F
    obj_y = (ideal[:, 1] - CY) / F
    obj = np.stack([obj_x, obj_y, np.ones_like(obj_x)], axis=1).reshape(-1, 1, 3)
    strong = opencv_coefficients("strong")
    t_project = median_of(lambda: cv2.projectPoints(obj, np.zeros(3), np.zeros(3), K, strong), 3)
    t_map = median_of(lambda: cv2.initUndistortRectifyMap(K, strong, None, K, (W, H), cv2.CV_32FC1))

    rate = lambda seconds, n=POINTS: n / seconds / 1e6
    map_rate = rate(t_map, W * H)
    rows = [
        ("forward f64", rate(criterion_seconds("forward", "f64")), "projectPoints", rate(t_project)),
        ("forward f64", rate(criterion_seconds("forward", "f64")), "initUndistortRectifyMap (per pixel)", map_rate),
        ("forward f32", rate(criterion_seconds("forward", "f32")), "initUndistortRectifyMap (per pixel)", map_rate),
    ]
    errors = []
    exact = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    for lens in LENSES:
        d = opencv_coefficients(lens)
        distorted = distort(ideal, d).reshape(-1, 1, 2)
        t_exact = median_of(lambda: cv2.undistortPoints(distorted, K, d, None, None, K, exact), 3)
        t_default = median_of(lambda: cv2.undistortPoints(distorted, K, d, None, K), 3)
        ours64 = rate(criterion_seconds("inverse", f"f64-{lens}"))
        ours32 = rate(criterion_seconds("inverse", f"f32-{lens}"))
        rows += [
            (f"inverse f64 {lens}, 1e-12 px", ours64, "undistortPoints, eps 1e-12", rate(t_exact)),
            (f"inverse f64 {lens}, 1e-12 px", ours64, "undistortPoints, 5 steps (default)", rate(t_default)),
            (f"inverse f32 {lens}, 1e-4 px", ours32, "undistortPoints, 5 steps (default)", rate(t_default)),
        ]
        default_err = np.linalg.norm(cv2.undistortPoints(distorted, K, d, None, K).reshape(-1, 2) - ideal, axis=1)
        errors.append((lens, default_err))

    print(f"\nOpenCV {cv2.__version__}, one thread; 1M points over {W}x{H}; M points/s")
    print(f"{'this crate':30} {'M/s':>8}   {'OpenCV':38} {'M/s':>8}  {'ratio':>7}")
    for ours_name, ours_rate, cv_name, cv_rate in rows:
        print(f"{ours_name:30} {ours_rate:8.1f}   {cv_name:38} {cv_rate:8.2f}  {ours_rate / cv_rate:6.1f}x")
    for lens, err in errors:
        print(f"OpenCV undistortPoints default error vs truth, {lens} lens: p50 {np.percentile(err, 50):.2e} px, "
              f"p99 {np.percentile(err, 99):.2e} px, max {err.max():.2e} px")
    maps_and_remap(strong, kornia_times() if "--kornia" in sys.argv else None)


def kornia_times():
    """benches/kornia's JSON line (milliseconds)."""
    run = subprocess.run(["cargo", "run", "--quiet", "--release", "--manifest-path",
                          str(ROOT / "benches" / "kornia" / "Cargo.toml"),
                          "--target-dir", str(ROOT / "target" / "kornia")],
                         cwd=ROOT, check=True, capture_output=True, text=True)
    print(run.stdout)
    return json.loads(run.stdout.strip().splitlines()[-1])


def print_table(rows, kornia):
    """Rows of (ours, ms, OpenCV's, ms, kornia-rs ms or None)."""
    header = f"{'this crate':30} {'ms':>8}   {'OpenCV':38} {'ms':>8}  {'ratio':>7}"
    if kornia is not None:
        header += f"   {'kornia-rs ms':>12}  {'ratio':>7}"
    print(header)
    for ours_name, ours_ms, cv_name, cv_ms, k_ms in rows:
        line = f"{ours_name:30} {ours_ms:8.2f}   {cv_name:38} {cv_ms:8.2f}  {cv_ms / ours_ms:6.2f}x"
        if kornia is not None:
            line += f"   {k_ms:12.2f}  {k_ms / ours_ms:6.2f}x" if k_ms else f"   {'-':>12}  {'-':>7}"
        print(line)


def textured_frame(channels):
    """benches/maps.rs's frame: RGB texture, its first channel for gray, alpha (u + v) % 256."""
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    planes = [u % 251, v % 241, (u ^ v) % 256, (u + v) % 256][:channels]
    return np.stack(planes, axis=2).astype(np.uint8) if channels > 1 else planes[0].astype(np.uint8)


def maps_and_remap(d, kornia=None):
    """benches/maps.rs: the strong lens at 1920x1080, a textured RGB frame (and gray, RGBA)."""
    frame = textured_frame(3)
    mx, my = cv2.initUndistortRectifyMap(K, d, None, K, (W, H), cv2.CV_32FC1)
    m1, m2 = cv2.initUndistortRectifyMap(K, d, None, K, (W, H), cv2.CV_16SC2)
    t_map = median_of(lambda: cv2.initUndistortRectifyMap(K, d, None, K, (W, H), cv2.CV_32FC1))
    t_map16 = median_of(lambda: cv2.initUndistortRectifyMap(K, d, None, K, (W, H), cv2.CV_16SC2))
    t_remap = median_of(lambda: cv2.remap(frame, mx, my, cv2.INTER_LINEAR))
    t_remap16 = median_of(lambda: cv2.remap(frame, m1, m2, cv2.INTER_LINEAR))
    ms = lambda group, name: criterion_seconds(group, name) * 1e3
    k = kornia or {}
    rows = [
        ("undistort_map f64 camera", ms("maps", "undistort_map-f64"), "initUndistortRectifyMap CV_32FC1", t_map * 1e3, k.get("kornia_map_ms")),
        ("undistort_map f32 camera", ms("maps", "undistort_map-f32"), "initUndistortRectifyMap CV_32FC1", t_map * 1e3, k.get("kornia_map_ms")),
        ("undistort_map_fixed", ms("maps", "undistort_map_fixed-f64"), "initUndistortRectifyMap CV_16SC2", t_map16 * 1e3, None),
        ("remap RGB, float map", ms("remap-rgb8", "float-map"), "remap INTER_LINEAR, float maps", t_remap * 1e3, k.get("kornia_remap_ms")),
        ("remap RGB, fixed map", ms("remap-rgb8", "fixed-map"), "remap INTER_LINEAR, fixed maps", t_remap16 * 1e3, None),
        ("remap RGB, TI LDC mesh m=3", ms("remap-rgb8", "ti-ldc-mesh-m3"), "remap INTER_LINEAR, float maps", t_remap * 1e3, k.get("kornia_remap_ms")),
    ]
    print(f"\n{W}x{H}, one thread; milliseconds per frame (ratio: the peer's time / ours, > 1 is faster)")
    print_table(rows, kornia)
    # Each pixel format against OpenCV's fastest remap of it (float or fixed maps), one thread.
    print(f"\n{W}x{H}, one thread, against OpenCV's fastest remap of the same frame; milliseconds per frame")
    print(f"{'frame':6} {'OpenCV float':>12} {'fixed':>8} {'fastest':>8}   "
          f"{'ours float':>10} {'ratio':>7}   {'fixed':>8} {'ratio':>7}   {'mesh':>8} {'ratio':>7}")
    for channels, group in ((1, "remap-gray8"), (3, "remap-rgb8"), (4, "remap-rgba8")):
        image = textured_frame(channels)
        cv_float = median_of(lambda: cv2.remap(image, mx, my, cv2.INTER_LINEAR)) * 1e3
        cv_fixed = median_of(lambda: cv2.remap(image, m1, m2, cv2.INTER_LINEAR)) * 1e3
        fastest = min(cv_float, cv_fixed)
        ours = [ms(group, name) for name in ("float-map", "fixed-map", "ti-ldc-mesh-m3")]
        cells = "   ".join(f"{t:8.2f} {fastest / t:6.2f}x" for t in ours)
        name = {1: "gray", 3: "RGB", 4: "RGBA"}[channels]
        print(f"{name:6} {cv_float:12.2f} {cv_fixed:8.2f} {fastest:8.2f}     {cells}")
    # Every core: ours in row bands (remap_parallel, threads 0), OpenCV at its default threads.
    cv2.setNumThreads(-1)
    threads = cv2.getNumThreads()
    t_remap_all = median_of(lambda: cv2.remap(frame, mx, my, cv2.INTER_LINEAR))
    t_remap16_all = median_of(lambda: cv2.remap(frame, m1, m2, cv2.INTER_LINEAR))
    cv2.setNumThreads(1)
    rows = [
        ("remap RGB, float map", ms("remap-rgb8", "float-map-all-cores"), "remap INTER_LINEAR, float maps", t_remap_all * 1e3, k.get("kornia_remap_all_cores_ms")),
        ("remap RGB, fixed map", ms("remap-rgb8", "fixed-map-all-cores"), "remap INTER_LINEAR, fixed maps", t_remap16_all * 1e3, None),
        ("remap RGB, TI LDC mesh m=3", ms("remap-rgb8", "ti-ldc-mesh-m3-all-cores"), "remap INTER_LINEAR, float maps", t_remap_all * 1e3, k.get("kornia_remap_all_cores_ms")),
    ]
    print(f"\n{W}x{H}, every core (ours: {os.cpu_count()} bands; OpenCV: {threads} threads; kornia-rs: rayon's pool); milliseconds per frame")
    print_table(rows, kornia)


if __name__ == "__main__":
    main()
