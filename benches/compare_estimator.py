#!/usr/bin/env python3
"""The estimator's latency beside onnxruntime, on the same machine in the same run.

Runs `cargo bench --features onnx --bench estimator` (tract, one thread), then times
onnxruntime (one thread) on the same model and input size, and PIL's grayscale + box
resize of a 1920x1080 photo (what training/train.py does). Prints milliseconds and the
ratios (onnxruntime time / ours: > 1 means ours is faster).

    pip install onnxruntime pillow numpy opencv-python-headless
    python3 benches/compare_estimator.py            # add --skip-cargo to reuse the last run
"""
import json
import pathlib
import subprocess
import sys

import numpy as np
import onnxruntime as ort
from PIL import Image

from compare_opencv import ROOT, best_of, criterion_seconds

MODEL = ROOT / "models" / "dbc-compact.onnx"


def main():
    if "--skip-cargo" not in sys.argv:
        subprocess.run(["cargo", "bench", "--features", "onnx", "--bench", "estimator"],
                       cwd=ROOT, check=True)
    ours = {n: criterion_seconds("estimator", n) for n in
            ["estimate_1920x1080", "preprocess_1920x1080", "network", "estimate_photo_1920x1080",
             "estimate_photo_1920x1080_network_only"]}
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    session = ort.InferenceSession(str(MODEL), options)
    shape = session.get_inputs()[0].shape
    image = np.random.default_rng(1).random((1, 1, shape[2], shape[3]), dtype=np.float32)
    size = np.array([[1.0, 1.0]], dtype=np.float32)
    feed = {"image": image, "size": size}
    session.run(None, feed)
    ort_net = best_of(lambda: session.run(None, feed), repeats=30)
    photo = Image.fromarray((np.arange(1920 * 1080 * 3) * 7919 % 251).astype(np.uint8)
                            .reshape(1080, 1920, 3))
    pil_pre = best_of(lambda: photo.convert("L").resize((shape[3], shape[2]), Image.Resampling.BOX),
                      repeats=10)
    rows = [
        ("network (tract vs onnxruntime)", ours["network"], ort_net),
        ("preprocess 1920x1080 (ours vs PIL)", ours["preprocess_1920x1080"], pil_pre),
        ("whole estimate 1920x1080 (ours vs onnxruntime + PIL)", ours["estimate_1920x1080"],
         ort_net + pil_pre),
        ("estimate bridge.jpg, with the lens head (vs onnxruntime + PIL)",
         ours["estimate_photo_1920x1080"], ort_net + pil_pre),
        ("estimate bridge.jpg, the network alone (vs onnxruntime + PIL)",
         ours["estimate_photo_1920x1080_network_only"], ort_net + pil_pre),
    ]
    for name, a, b in rows:
        print(f"{name:<64} {a * 1e3:8.2f} ms vs {b * 1e3:8.2f} ms  ratio {b / a:5.2f}")
    print(json.dumps({name: {"ours_ms": a * 1e3, "reference_ms": b * 1e3} for name, a, b in rows}))


if __name__ == "__main__":
    main()
