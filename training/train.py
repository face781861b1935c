"""Train a Deep-BrownConrady regressor on data written by `examples/generate.rs`, and
export it to ONNX for `brown_conrady::estimator` (tract).

    python3 training/train.py --data DIR [DIR ...] --out models/dbc-compact.onnx

The design of the paper's DBC v3: a convolutional backbone adapted for regression, the
normalized image size concatenated into the final feature vector before the regression
head, MSE on normalized targets, AdamW with a multi-step learning-rate schedule, batches
that hold one image size each. `--backbone resnet34` is the paper-size backbone
(BasicBlock [3, 4, 6, 3]); the default `compact` trains on a 2-core CPU.

Runs on the CPU, on a GPU when one is present, and under `torchrun` (DDP) unchanged.
"""

import argparse
import json
import math
import os
import random
import time

import numpy as np
import torch
import torch.distributed as dist
import torch.nn as nn
import torch.nn.functional as F
from PIL import Image

# Network input: grayscale, area-downscaled to this size whatever the photo's size; the
# photo's own size reaches the head as (width / SIZE_SCALE[0], height / SIZE_SCALE[1]).
INPUT_WIDTH, INPUT_HEIGHT = 192, 108
SIZE_SCALE = (1920.0, 1080.0)
PIXEL_MEAN, PIXEL_STD = 0.5, 0.25
OUTPUT_ORDER = ["hfov_rad", "k1", "k2", "k3", "p1", "p2", "cx_over_width", "cy_over_height"]


def preprocess(image: Image.Image) -> np.ndarray:
    """Grayscale (ITU-R 601 luma), box-filtered resize, scaled to [0, 1]: the same steps
    as `brown_conrady::estimator::preprocess`."""
    gray = image.convert("L")
    small = gray.resize((INPUT_WIDTH, INPUT_HEIGHT), Image.Resampling.BOX)
    return np.asarray(small, dtype=np.uint8)


def targets_of(label: dict) -> list:
    return [
        math.radians(label["hfov_deg"]),
        label["k1"], label["k2"], label["k3"], label["p1"], label["p2"],
        label["cx"] / label["width"], label["cy"] / label["height"],
    ]


def load(dirs):
    """All images of the given dataset directories, preprocessed, with their labels."""
    images, sizes, targets, splits = [], [], [], []
    for d in dirs:
        with open(os.path.join(d, "labels.jsonl")) as f:
            for line in f:
                label = json.loads(line)
                with Image.open(os.path.join(d, label["file"])) as im:
                    images.append(preprocess(im))
                sizes.append((label["width"], label["height"]))
                targets.append(targets_of(label))
                splits.append(label["split"])
    return (np.stack(images), np.array(sizes, dtype=np.float32),
            np.array(targets, dtype=np.float64), np.array(splits))


def conv_bn(cin, cout, stride):
    return [nn.Conv2d(cin, cout, 3, stride=stride, padding=1, bias=False),
            nn.BatchNorm2d(cout), nn.ReLU(inplace=True)]


class CompactNet(nn.Module):
    """Five stride-2 conv stages (the middle three with a second conv), a 2x3 spatial pool
    of the final 4x6 map that keeps where features are (the distortion lives at the
    borders; ONNX needs the pool to divide the map), and a two-layer head: about 60 M
    multiply-adds at 192x108, so it trains on a 2-core CPU."""

    def __init__(self, widths=(16, 32, 64, 128, 160)):
        super().__init__()
        layers, c = [], 1
        for i, w in enumerate(widths):
            layers += conv_bn(c, w, 2)
            if 0 < i < len(widths) - 1:
                layers += conv_bn(w, w, 1)
            c = w
        self.features = nn.Sequential(*layers)
        self.pool = nn.AdaptiveAvgPool2d((2, 3))
        self.feature_count = c * 6

    def forward(self, x):
        return torch.flatten(self.pool(self.features(x)), 1)


class BasicBlock(nn.Module):
    def __init__(self, cin, cout, stride):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.down = None
        if stride != 1 or cin != cout:
            self.down = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False),
                                      nn.BatchNorm2d(cout))

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = self.bn2(self.conv2(y))
        return F.relu(y + (x if self.down is None else self.down(x)))


class ResNet34(nn.Module):
    """The authors' ResNet-34-shaped backbone: BasicBlock [3, 4, 6, 3] on grayscale."""

    def __init__(self):
        super().__init__()
        self.stem = nn.Sequential(nn.Conv2d(1, 64, 7, 2, 3, bias=False), nn.BatchNorm2d(64),
                                  nn.ReLU(inplace=True), nn.MaxPool2d(3, 2, 1))
        blocks, cin = [], 64
        for cout, n, stride in [(64, 3, 1), (128, 4, 2), (256, 6, 2), (512, 3, 2)]:
            for i in range(n):
                blocks.append(BasicBlock(cin, cout, stride if i == 0 else 1))
                cin = cout
        self.blocks = nn.Sequential(*blocks)
        self.pool = nn.AdaptiveAvgPool2d(1)
        self.feature_count = 512

    def forward(self, x):
        return torch.flatten(self.pool(self.blocks(self.stem(x))), 1)


class DeepBrownConrady(nn.Module):
    """Backbone features ++ normalized image size -> regression head (normalized targets)."""

    def __init__(self, backbone: str):
        super().__init__()
        self.backbone = CompactNet() if backbone == "compact" else ResNet34()
        n = self.backbone.feature_count + 2
        self.head = nn.Sequential(nn.Linear(n, 256), nn.ReLU(inplace=True),
                                  nn.Linear(256, len(OUTPUT_ORDER)))

    def forward(self, image, size):
        x = (image - PIXEL_MEAN) / PIXEL_STD
        return self.head(torch.cat([self.backbone(x), size], dim=1))


def corner_powers(hfov, aspect):
    """Per target, the power of the normalized corner radius r = tan(hfov/2)·sqrt(1 + aspect²)
    that turns a coefficient into its effect at the image corner: k1·r², k2·r⁴, k3·r⁶,
    p1·r, p2·r (and 1 for hfov and the principal point)."""
    r = torch.tan(0.5 * hfov) * torch.sqrt(1 + aspect * aspect)
    one = torch.ones_like(r)
    return torch.stack([one, r ** 2, r ** 4, r ** 6, r, r, one, one], dim=1)


class CornerTargets(nn.Module):
    """Regresses the coefficients' effect at the image corner instead of the coefficients:
    the adaptive ranges make k2 and k3 heavy-tailed and FOV-dependent (k3 reaches ±100 at
    narrow fields of view), their corner effects are not. The exported graph converts back
    with its own predicted H-FOV, so it outputs the paper's normalized targets
    [hfov, k1, k2, k3, p1, p2, cx/W, cy/H] like the plain model."""

    def __init__(self, net, corner_mean, corner_scale, mean, scale):
        super().__init__()
        self.net = net
        for name, v in [("corner_mean", corner_mean), ("corner_scale", corner_scale),
                        ("mean", mean), ("scale", scale)]:
            self.register_buffer(name, torch.tensor(v, dtype=torch.float32))

    def forward(self, image, size):
        """In training mode the normalized corner effects (what the loss sees); in eval mode
        (validation, export) the paper's normalized targets."""
        if self.training:
            return self.net(image, size)
        c = self.net(image, size) * self.corner_scale + self.corner_mean
        hfov = c[:, 0].clamp(0.05, 3.0)
        aspect = (size[:, 1] / size[:, 0]) * (SIZE_SCALE[1] / SIZE_SCALE[0])
        values = c / corner_powers(hfov, aspect)
        values = torch.cat([hfov[:, None], values[:, 1:]], dim=1)
        return (values - self.mean) / self.scale


def batches_by_size(indices, sizes, batch, rng):
    """Shuffled batches, each of one image size (the paper's v2 sampler)."""
    groups = {}
    for i in indices:
        groups.setdefault(tuple(sizes[i]), []).append(i)
    out = []
    for members in groups.values():
        rng.shuffle(members)
        out += [members[k:k + batch] for k in range(0, len(members), batch)]
    rng.shuffle(out)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", nargs="+", required=True, help="dataset directories")
    ap.add_argument("--out", default="models/dbc-compact.onnx")
    ap.add_argument("--backbone", choices=["compact", "resnet34"], default="compact")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--weight-decay", type=float, default=1e-4)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--threads", type=int, default=0, help="CPU threads (0: torch default)")
    ap.add_argument("--checkpoint", help="also save the PyTorch weights here")
    ap.add_argument("--targets", choices=["paper", "corner"], default="corner",
                    help="regress the paper's coefficients, or their effect at the image corner "
                         "(converted back inside the exported graph)")
    ap.add_argument("--target-clip", type=float, default=0.0,
                    help="clip normalized targets to +-this many standard deviations in the "
                         "loss (0: off); the adaptive ranges give k2 and k3 heavy tails")
    args = ap.parse_args()

    distributed = "WORLD_SIZE" in os.environ
    rank, world = 0, 1
    device = torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if distributed:
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
        rank, world = dist.get_rank(), dist.get_world_size()
        if device.type == "cuda":
            device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
            torch.cuda.set_device(device)
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = random.Random(args.seed)

    images, sizes, targets, splits = load(args.data)
    train = np.flatnonzero(splits == "train")
    val = np.flatnonzero(splits == "val")
    mean = targets[train].mean(axis=0)
    scale = np.maximum(targets[train].std(axis=0), 1e-6)
    normalized = ((targets - mean) / scale).astype(np.float32)
    fit = targets  # what the network regresses
    if args.targets == "corner":
        aspect = torch.from_numpy(sizes[:, 1] / sizes[:, 0]).double()
        fit = targets * corner_powers(torch.from_numpy(targets[:, 0]), aspect).numpy()
    fit_mean = fit[train].mean(axis=0)
    fit_scale = np.maximum(fit[train].std(axis=0), 1e-6)
    fit_normalized = ((fit - fit_mean) / fit_scale).astype(np.float32)
    if args.target_clip > 0:
        fit_normalized = np.clip(fit_normalized, -args.target_clip, args.target_clip)
    size_input = sizes / np.array(SIZE_SCALE, dtype=np.float32)
    if rank == 0:
        print(f"{len(images)} images: {len(train)} train, {len(val)} val; device {device}, "
              f"{world} process(es), backbone {args.backbone}", flush=True)

    model = DeepBrownConrady(args.backbone)
    if args.targets == "corner":
        model = CornerTargets(model, fit_mean, fit_scale, mean, scale)
    model = model.to(device)
    net = nn.parallel.DistributedDataParallel(model) if distributed else model
    opt = torch.optim.AdamW(net.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    milestones = [args.epochs // 3, 2 * args.epochs // 3]  # the paper: 20 and 40 of 60
    sched = torch.optim.lr_scheduler.MultiStepLR(opt, milestones, gamma=0.1)
    to_tensor = lambda idx: (  # noqa: E731
        torch.from_numpy(images[idx]).float().div_(255).unsqueeze(1).to(device),
        torch.from_numpy(size_input[idx]).to(device),
        torch.from_numpy(fit_normalized[idx]).to(device),
        torch.from_numpy(normalized[idx]).to(device))

    start = time.time()
    for epoch in range(args.epochs):
        net.train()
        plan = batches_by_size(list(train), sizes, args.batch, rng)
        # Every process takes the same number of batches (DDP synchronizes each step).
        plan = plan[: len(plan) // world * world][rank::world]
        total, count = 0.0, 0
        for idx in plan:
            x, s, y, _ = to_tensor(idx)
            loss = F.mse_loss(net(x, s), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total, count = total + loss.item() * len(idx), count + len(idx)
        sched.step()
        net.eval()
        with torch.no_grad():
            val_loss = 0.0
            for idx in batches_by_size(list(val), sizes, 256, rng):
                x, s, _, y = to_tensor(idx)
                val_loss += F.mse_loss(model(x, s), y, reduction="sum").item() / len(OUTPUT_ORDER)
            val_loss /= len(val)
        if rank == 0:
            print(f"epoch {epoch + 1}/{args.epochs}: train loss {total / count:.4f}, "
                  f"val mse {val_loss:.4f} (paper targets), {time.time() - start:.0f} s",
                  flush=True)

    if rank == 0:
        model = model.cpu().eval()
        if args.checkpoint:
            torch.save({"model": model.state_dict(), "mean": mean, "scale": scale,
                        "args": vars(args)}, args.checkpoint)
        export(model, mean, scale, args, time.time() - start, len(train))
    if distributed:
        dist.destroy_process_group()


def check_input(width, height):
    """The fixed input of the agreement check, which the Rust tests rebuild."""
    y, x = np.mgrid[0:height, 0:width]
    image = ((x * 7 + y * 13) % 256).astype(np.float32) / 255.0
    return torch.from_numpy(image)[None, None], torch.tensor([[0.25, 0.25]])


def export_onnx(model, path, width, height, metadata):
    """Writes `model` as ONNX with `metadata`, checks onnxruntime against PyTorch on the
    fixed input, and writes PyTorch's output next to it (`.check.json`) for tract."""
    import onnx
    import onnxruntime as ort
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    image, size = check_input(width, height)
    torch.onnx.export(model, (image, size), path, input_names=["image", "size"],
                      output_names=["parameters"], opset_version=17, dynamo=False)
    proto = onnx.load(path)
    for k, v in metadata.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = k, v
    onnx.save(proto, path)
    with torch.no_grad():
        want = model(image, size).numpy()
    got = ort.InferenceSession(path).run(None, {"image": image.numpy(), "size": size.numpy()})[0]
    err = float(np.abs(got - want).max())
    assert err < 1e-4, err
    with open(os.path.splitext(path)[0] + ".check.json", "w") as f:
        json.dump({"input": "image[y][x] = ((7x + 13y) mod 256) / 255, size = [0.25, 0.25]",
                   "output": [float(v) for v in want.reshape(-1)]}, f, indent=1)
    print(f"wrote {path}; onnxruntime vs torch max difference {err:.2e}", flush=True)


def metadata_for(width, height, mean, scale, backbone, training):
    return {
        "brown_conrady.format": "1",
        "input_width": str(width),
        "input_height": str(height),
        "pixel_scale": "1/255",
        "size_scale": json.dumps(list(SIZE_SCALE)),
        "output_order": json.dumps(OUTPUT_ORDER),
        "target_mean": json.dumps([float(v) for v in mean]),
        "target_scale": json.dumps([float(v) for v in scale]),
        "backbone": backbone,
        "training": json.dumps(training),
    }


def export(model, mean, scale, args, seconds, train_count):
    training = {"epochs": args.epochs, "batch": args.batch, "lr": args.lr, "seed": args.seed,
                "target_clip": args.target_clip, "targets": args.targets,
                "train_images": train_count, "seconds": round(seconds),
                "data": [os.path.basename(os.path.normpath(d)) for d in args.data]}
    export_onnx(model, args.out, INPUT_WIDTH, INPUT_HEIGHT,
                metadata_for(INPUT_WIDTH, INPUT_HEIGHT, mean, scale, args.backbone, training))


if __name__ == "__main__":
    main()
