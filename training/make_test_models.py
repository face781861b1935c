"""Writes the small ONNX files the Rust tests load (tests/data/models/): a tiny valid
model with its PyTorch output for the agreement check, and broken variants for the error
paths. Deterministic for its seed.

    python3 training/make_test_models.py
"""

import os

import torch
import torch.nn as nn

import train

OUT = os.path.join(os.path.dirname(__file__), "..", "tests", "data", "models")
WIDTH, HEIGHT = 32, 18


class Tiny(nn.Module):
    """A conv, a pool, the size concatenated, a linear head: the real model's shape."""

    def __init__(self, outputs=8):
        super().__init__()
        self.conv = nn.Conv2d(1, 4, 3, stride=2, padding=1)
        self.pool = nn.AdaptiveAvgPool2d((1, 2))  # the 9x16 map, by factors (for ONNX)
        self.head = nn.Linear(4 * 2 + 2, outputs)

    def forward(self, image, size):
        x = torch.flatten(self.pool(torch.relu(self.conv(image))), 1)
        return self.head(torch.cat([x, size], dim=1))


class TinySigma(nn.Module):
    """Tiny with a second output: a standard deviation per parameter."""

    def __init__(self):
        super().__init__()
        self.net = Tiny(outputs=16)

    def forward(self, image, size):
        out = self.net(image, size)
        return out[:, :8], torch.exp(out[:, 8:])


def main():
    torch.manual_seed(7)
    os.makedirs(OUT, exist_ok=True)
    mean = [1.2, -0.05, 0.01, 0.0, 0.0, 0.0, 0.5, 0.5]
    scale = [0.5, 0.1, 0.05, 0.01, 0.005, 0.005, 0.03, 0.03]
    meta = train.metadata_for(WIDTH, HEIGHT, mean, scale, "tiny", {"note": "test model"})
    tiny = Tiny().eval()
    train.export_onnx(tiny, os.path.join(OUT, "tiny.onnx"), WIDTH, HEIGHT, meta)
    no_meta = {k: v for k, v in meta.items() if k != "target_mean"}
    train.export_onnx(tiny, os.path.join(OUT, "missing-mean.onnx"), WIDTH, HEIGHT, no_meta)
    train.export_onnx(Tiny(outputs=5).eval(), os.path.join(OUT, "five-outputs.onnx"),
                      WIDTH, HEIGHT, meta)
    wrong_size = dict(meta, input_width="40")
    train.export_onnx(tiny, os.path.join(OUT, "wrong-input-size.onnx"), WIDTH, HEIGHT,
                      wrong_size)
    sigma_meta = train.metadata_for(WIDTH, HEIGHT, mean, scale, "tiny-sigma",
                                    {"note": "test model"}, letterbox=True)
    train.export_onnx(TinySigma().eval(), os.path.join(OUT, "tiny-sigma.onnx"), WIDTH, HEIGHT,
                      sigma_meta)
    for name in ["missing-mean", "five-outputs", "wrong-input-size"]:
        os.remove(os.path.join(OUT, name + ".check.json"))


if __name__ == "__main__":
    main()
