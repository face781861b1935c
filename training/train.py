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
import sys
import time

import numpy as np
import torch
import torch.distributed as dist
import torch.nn as nn
import torch.nn.functional as F
from PIL import Image

from labels import OUTPUT_ORDER, targets_of

# Network input: grayscale, area-downscaled to this size (squashed, or with --letterbox
# scaled to fit with the aspect kept and centred on mid-grey); the photo's own size reaches
# the head as (width / SIZE_SCALE[0], height / SIZE_SCALE[1]).
INPUT_WIDTH, INPUT_HEIGHT = 192, 108
LETTERBOX_PAD = 0.5
SIZE_SCALE = (1920.0, 1080.0)
PIXEL_MEAN, PIXEL_STD = 0.5, 0.25


def letterbox_placement(width, height):
    """(x, y, w, h) of a photo in a letterbox input, as
    `brown_conrady::estimator::letterbox_placement`: scaled by min(W/w, H/h), each side
    rounded half up and at least 1, centred (offsets rounded down)."""
    scale = min(INPUT_WIDTH / width, INPUT_HEIGHT / height)
    cw = min(max(int(math.floor(width * scale + 0.5)), 1), INPUT_WIDTH)
    ch = min(max(int(math.floor(height * scale + 0.5)), 1), INPUT_HEIGHT)
    return (INPUT_WIDTH - cw) // 2, (INPUT_HEIGHT - ch) // 2, cw, ch


def preprocess(image: Image.Image, letterbox: bool) -> np.ndarray:
    """Grayscale (ITU-R 601 luma), box-filtered resize: the same steps as
    `brown_conrady::estimator::preprocess`, as uint8 levels. With `letterbox` the photo
    fills only its placement; `pad` sets the rest to LETTERBOX_PAD at batch time."""
    gray = image.convert("L")
    x, y, w, h = (letterbox_placement(*gray.size) if letterbox
                  else (0, 0, INPUT_WIDTH, INPUT_HEIGHT))
    canvas = np.zeros((INPUT_HEIGHT, INPUT_WIDTH), dtype=np.uint8)
    canvas[y:y + h, x:x + w] = np.asarray(gray.resize((w, h), Image.Resampling.BOX))
    return canvas


def pad(batch: torch.Tensor, width, height, letterbox: bool) -> torch.Tensor:
    """Sets a batch's letterbox bars (all its images have the size width x height) to
    LETTERBOX_PAD."""
    if letterbox:
        x, y, w, h = letterbox_placement(width, height)
        inside = torch.zeros_like(batch, dtype=torch.bool)
        inside[..., y:y + h, x:x + w] = True
        batch = torch.where(inside, batch, torch.full_like(batch, LETTERBOX_PAD))
    return batch


def load(dirs, letterbox):
    """All images of the given dataset directories, preprocessed, with their labels."""
    images, sizes, targets, splits = [], [], [], []
    for d in dirs:
        with open(os.path.join(d, "labels.jsonl")) as f:
            for line in f:
                label = json.loads(line)
                with Image.open(os.path.join(d, label["file"])) as im:
                    images.append(preprocess(im, letterbox))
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


N_OUT = len(OUTPUT_ORDER)
HFOV_RANGE_RAD = (math.radians(25.0), math.radians(155.0))
LOG_SIGMA_RANGE = (-7.0, 3.0)


class DeepBrownConrady(nn.Module):
    """Backbone features ++ normalized image size -> regression head (normalized targets).
    With `uncertainty` the head also gives a log standard deviation per target: in eval
    mode the model returns (targets, standard deviations)."""

    def __init__(self, backbone: str, uncertainty: bool = False):
        super().__init__()
        self.backbone = CompactNet() if backbone == "compact" else ResNet34()
        self.uncertainty = uncertainty
        n = self.backbone.feature_count + 2
        self.head = nn.Sequential(nn.Linear(n, 256), nn.ReLU(inplace=True),
                                  nn.Linear(256, N_OUT * (2 if uncertainty else 1)))

    def raw(self, image, size):
        """Means, then log standard deviations (with `uncertainty`)."""
        x = (image - PIXEL_MEAN) / PIXEL_STD
        return self.head(torch.cat([self.backbone(x), size], dim=1))

    def forward(self, image, size):
        return self.from_raw(self.raw(image, size), size)

    def from_raw(self, out, size):
        """The model's output from `raw`'s."""
        if self.training or not self.uncertainty:
            return out
        return out[:, :N_OUT], torch.exp(out[:, N_OUT:].clamp(*LOG_SIGMA_RANGE))


def loss_of(out, y):
    """MSE on the means; with standard deviations, plus their Gaussian negative
    log-likelihood given the means held fixed, so the uncertainty does not change what
    the means learn."""
    mu = out[:, :N_OUT]
    loss = F.mse_loss(mu, y)
    if out.shape[1] > N_OUT:
        log_sigma = out[:, N_OUT:].clamp(*LOG_SIGMA_RANGE)
        z2 = (y - mu.detach()) ** 2 * torch.exp(-2 * log_sigma)
        loss = loss + (log_sigma + 0.5 * z2).mean()
    return loss


def corner_powers(hfov, aspect):
    """Per target, the power of the normalized corner radius r = tan(hfov/2)·sqrt(1 + aspect²)
    that turns a coefficient into its effect at the image corner: k1·r², k2·r⁴, k3·r⁶,
    p1·r, p2·r (and 1 for hfov and the principal point)."""
    r = torch.tan(0.5 * hfov) * torch.sqrt(1 + aspect * aspect)
    one = torch.ones_like(r)
    return torch.stack([one, r ** 2, r ** 4, r ** 6, r, r, one, one], dim=1)


# With --targets profile the radial terms are regressed as the radial profile they make:
# the share by which a point at these fractions of the corner's radius moves,
# d(a) = e1·a² + e2·a⁴ + e3·a⁶ for the corner effects e1-e3. Lenses split one profile
# among k1, k2 and k3 in many ways (their corner effects are strongly anti-correlated),
# and it is the profile that bends the lines.
PROFILE_RADII = (0.5, 0.75, 1.0)


def profile_matrix():
    """M with profile = M · (e1, e2, e3)."""
    return np.array([[a ** (2 * j) for j in (1, 2, 3)] for a in PROFILE_RADII])


class CornerTargets(nn.Module):
    """Regresses the coefficients' effect at the image corner instead of the coefficients:
    the adaptive ranges make k2 and k3 heavy-tailed and FOV-dependent (k3 reaches ±100 at
    narrow fields of view), their corner effects are not. The exported graph converts back
    with its own predicted H-FOV, so it outputs the paper's normalized targets
    [hfov, k1, k2, k3, p1, p2, cx/W, cy/H] like the plain model."""

    def __init__(self, net, corner_mean, corner_scale, mean, scale, profile=False):
        super().__init__()
        self.net = net
        # The corner effects of k1-k3 from the regressed radial profile (identity without
        # --targets profile).
        unmix = np.linalg.inv(profile_matrix()) if profile else np.eye(3)
        self.register_buffer("unmix", torch.tensor(unmix, dtype=torch.float32))
        for name, v in [("corner_mean", corner_mean), ("corner_scale", corner_scale),
                        ("mean", mean), ("scale", scale)]:
            self.register_buffer(name, torch.tensor(v, dtype=torch.float32))

    def raw(self, image, size):
        """What the network regresses: the normalized corner effects (then log standard
        deviations, with uncertainty)."""
        return self.net.raw(image, size)

    def forward(self, image, size):
        """In training mode the normalized corner effects (what the loss sees); in eval mode
        (validation, export) the paper's normalized targets (and, with uncertainty, their
        standard deviations in the same units, through the predicted H-FOV's powers)."""
        return self.from_raw(self.raw(image, size), size)

    def from_raw(self, out, size):
        """The model's output from `raw`'s."""
        if self.training:
            return out
        c = out[:, :N_OUT] * self.corner_scale + self.corner_mean
        c = torch.cat([c[:, :1], c[:, 1:4] @ self.unmix.T, c[:, 4:]], dim=1)
        # Within the training cameras' H-FOV (30°-150°, with slack): outside it the powers
        # of a tiny field of view turn any corner effect into an enormous coefficient.
        hfov = c[:, 0].clamp(*HFOV_RANGE_RAD)
        aspect = (size[:, 1] / size[:, 0]) * (SIZE_SCALE[1] / SIZE_SCALE[0])
        powers = corner_powers(hfov, aspect)
        values = c / powers
        values = torch.cat([hfov[:, None], values[:, 1:]], dim=1)
        normalized = (values - self.mean) / self.scale
        if not self.net.uncertainty:
            return normalized
        # Standard deviations through the conversion (first order): a coefficient's
        # corner effect c over r(hfov)^p also moves with the H-FOV,
        # d ln r / d hfov = 1 / sin(hfov), so its variance gains (value · p · σ_hfov / sin)².
        sigma_c = torch.exp(out[:, N_OUT:].clamp(*LOG_SIGMA_RANGE)) * self.corner_scale
        # Through the profile's unmixing as if its three values were independent.
        radial = torch.sqrt((sigma_c[:, 1:4] ** 2) @ (self.unmix ** 2).T)
        sigma_c = torch.cat([sigma_c[:, :1], radial, sigma_c[:, 4:]], dim=1)
        exponents = torch.tensor([0.0, 2, 4, 6, 1, 1, 0, 0], device=values.device)
        through_fov = values * exponents * (sigma_c[:, :1] / torch.sin(hfov)[:, None])
        sigma = torch.sqrt((sigma_c / powers) ** 2 + through_fov ** 2)
        return normalized, sigma / self.scale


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
    ap.add_argument("--init", help="start from the weights of this checkpoint (an earlier "
                    "stage of a curriculum, such as real lenses at --real-lens-gain 3), with "
                    "this data's target normalization and a fresh optimizer and schedule; "
                    "ignored when --checkpoint resumes")
    ap.add_argument("--checkpoint", help="save the PyTorch weights, optimizer and schedule "
                    "here after every epoch, and resume from it when it exists")
    ap.add_argument("--uncertainty", action="store_true",
                    help="also predict a standard deviation per target (Gaussian negative "
                         "log-likelihood; a second ONNX output `sigma`)")
    ap.add_argument("--size-jitter", default="",
                    help="MIN_W,MAX_W: in training, feed each batch's size input as if its "
                         "images were W pixels wide, W log-uniform in [MIN_W, MAX_W] (aspect "
                         "kept), so the network does not tie its answer to the small size "
                         "of the training images (the labels do not depend on it); "
                         "default: off")
    ap.add_argument("--letterbox", action="store_true",
                    help="keep the photo's aspect: scale it to fit the input, centred on "
                         "mid-grey (metadata resize=letterbox); default: squash")
    ap.add_argument("--input", default="192x108",
                    help="WxH of the network input (default 192x108); the pool needs the final "
                         "map, a 32nd of it rounded up, to divide into 2x3")
    ap.add_argument("--targets", choices=["paper", "corner", "profile"], default="corner",
                    help="regress the paper's coefficients, their effect at the image corner, "
                         "or (profile) that with k1-k3 as the radial profile they make "
                         "(converted back inside the exported graph)")
    ap.add_argument("--target-clip", type=float, default=0.0,
                    help="clip normalized targets to +-this many standard deviations in the "
                         "loss (0: off); the adaptive ranges give k2 and k3 heavy tails")
    args = ap.parse_args()
    global INPUT_WIDTH, INPUT_HEIGHT
    try:
        INPUT_WIDTH, INPUT_HEIGHT = (int(v) for v in args.input.split("x"))
    except ValueError:
        ap.error(f"--input {args.input!r}: expected WxH, such as 384x192")
    final = (math.ceil(INPUT_HEIGHT / 32), math.ceil(INPUT_WIDTH / 32))
    if min(INPUT_WIDTH, INPUT_HEIGHT) < 32 or final[0] % 2 or final[1] % 3:
        ap.error(f"--input {args.input}: the final {final[1]}x{final[0]} map does not divide "
                 "into the 2x3 pool (384x192 and 288x162 do)")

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

    images, sizes, targets, splits = load(args.data, args.letterbox)
    train = np.flatnonzero(splits == "train")
    val = np.flatnonzero(splits == "val")
    mean = targets[train].mean(axis=0)
    scale = np.maximum(targets[train].std(axis=0), 1e-6)
    normalized = ((targets - mean) / scale).astype(np.float32)
    fit = targets  # what the network regresses
    if args.targets in ("corner", "profile"):
        aspect = torch.from_numpy(sizes[:, 1] / sizes[:, 0]).double()
        fit = targets * corner_powers(torch.from_numpy(targets[:, 0]), aspect).numpy()
        if args.targets == "profile":
            fit[:, 1:4] = fit[:, 1:4] @ profile_matrix().T
    fit_mean = fit[train].mean(axis=0)
    fit_scale = np.maximum(fit[train].std(axis=0), 1e-6)
    fit_normalized = ((fit - fit_mean) / fit_scale).astype(np.float32)
    if args.target_clip > 0:
        fit_normalized = np.clip(fit_normalized, -args.target_clip, args.target_clip)
    size_input = sizes / np.array(SIZE_SCALE, dtype=np.float32)
    if rank == 0:
        print(f"{len(images)} images: {len(train)} train, {len(val)} val; device {device}, "
              f"{world} process(es), backbone {args.backbone}", flush=True)

    model = DeepBrownConrady(args.backbone, args.uncertainty)
    if args.targets in ("corner", "profile"):
        model = CornerTargets(model, fit_mean, fit_scale, mean, scale,
                              profile=args.targets == "profile")
    model = model.to(device)
    net = nn.parallel.DistributedDataParallel(model) if distributed else model
    opt = torch.optim.AdamW(net.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    milestones = [args.epochs // 3, 2 * args.epochs // 3]  # the paper: 20 and 40 of 60
    sched = torch.optim.lr_scheduler.MultiStepLR(opt, milestones, gamma=0.1)
    to_tensor = lambda idx: (  # noqa: E731
        pad(torch.from_numpy(images[idx]).float().div_(255).unsqueeze(1),
            *sizes[idx[0]], args.letterbox).to(device),
        torch.from_numpy(size_input[idx]).to(device),
        torch.from_numpy(fit_normalized[idx]).to(device),
        torch.from_numpy(normalized[idx]).to(device))

    jitter = [float(v) for v in args.size_jitter.split(",")] if args.size_jitter else None

    def jittered(size_batch):
        if jitter is None:
            return size_batch
        width = math.exp(rng.uniform(math.log(jitter[0]), math.log(jitter[1])))
        return size_batch * (width / SIZE_SCALE[0] / float(size_batch[0, 0]))

    start, first_epoch, spent = time.time(), 0, 0.0
    if args.init and not (args.checkpoint and os.path.exists(args.checkpoint)):
        state = torch.load(args.init, weights_only=False)
        saved = state.get("args", {}).get("input", "192x108")
        if saved != args.input:
            sys.exit(f"{args.init} was trained with --input {saved}, not {args.input}")
        # The normalization buffers are this data's: everything else comes from the stage.
        buffers = {"corner_mean", "corner_scale", "mean", "scale", "unmix"}
        weights = {k: v for k, v in state["model"].items() if k not in buffers}
        missing, unexpected = model.load_state_dict(weights, strict=False)
        if unexpected or set(missing) - buffers:
            sys.exit(f"{args.init} does not fit this model: missing {missing}, "
                     f"unexpected {unexpected}")
        if rank == 0:
            print(f"initialized from {args.init} (its epoch {state['epoch']})", flush=True)
    if args.checkpoint and os.path.exists(args.checkpoint):
        state = torch.load(args.checkpoint, weights_only=False)
        # The weights fit any input size (the pool adapts): refuse to go on at another.
        saved = state.get("args", {}).get("input", "192x108")
        if saved != args.input:
            sys.exit(f"{args.checkpoint} was trained with --input {saved}, not {args.input}")
        # Checkpoints from before --targets profile have no unmixing (the identity).
        if "unmix" in model.state_dict():
            state["model"].setdefault("unmix", model.state_dict()["unmix"])
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        sched.load_state_dict(state["schedule"])
        rng.setstate(state["rng"])
        torch.set_rng_state(state["torch_rng"])
        first_epoch, spent = state["epoch"], state["seconds"]
        if rank == 0:
            print(f"resumed from {args.checkpoint} after epoch {first_epoch}", flush=True)
    start -= spent
    for epoch in range(first_epoch, args.epochs):
        net.train()
        plan = batches_by_size(list(train), sizes, args.batch, rng)
        # Every process takes the same number of batches (DDP synchronizes each step).
        plan = plan[: len(plan) // world * world][rank::world]
        total, count = 0.0, 0
        for idx in plan:
            x, s, y, _ = to_tensor(idx)
            loss = loss_of(net(x, jittered(s)), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total, count = total + loss.item() * len(idx), count + len(idx)
        sched.step()
        net.eval()
        with torch.no_grad():
            val_loss, z2, per_target = 0.0, torch.zeros(N_OUT), torch.zeros(N_OUT)
            # What the network regresses (with --targets corner, the corner effects).
            per_fit = torch.zeros(N_OUT)
            for idx in batches_by_size(list(val), sizes, 256, rng):
                x, s, y_fit, y = to_tensor(idx)
                raw = model.raw(x, s)
                out = model.from_raw(raw, s)
                per_fit += ((raw[:, :N_OUT] - y_fit) ** 2).sum(dim=0).cpu()
                pred = out[0] if isinstance(out, tuple) else out
                val_loss += F.mse_loss(pred, y, reduction="sum").item() / N_OUT
                per_target += ((pred - y) ** 2).sum(dim=0).cpu()
                if isinstance(out, tuple):
                    z2 += (((y - pred) / out[1]) ** 2).clamp(max=100).sum(dim=0).cpu()
            val_loss /= len(val)
            calibration = ("" if not args.uncertainty else
                           ", val mean z² per target " +
                           " ".join(f"{v:.2f}" for v in (z2 / len(val)).tolist()))
        if rank == 0:
            print(f"epoch {epoch + 1}/{args.epochs}: train loss {total / count:.4f}, "
                  f"val mse {val_loss:.4f} (paper targets; per target "
                  + " ".join(f"{v:.3f}" for v in (per_target / len(val)).tolist())
                  + "; regressed " + " ".join(f"{v:.3f}" for v in (per_fit / len(val)).tolist())
                  + f"){calibration}, "
                  f"{time.time() - start:.0f} s", flush=True)
            if args.checkpoint:
                # Written whole, then renamed: a session that stops mid-write keeps the last.
                torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(),
                            "schedule": sched.state_dict(), "rng": rng.getstate(),
                            "torch_rng": torch.get_rng_state(), "epoch": epoch + 1,
                            "seconds": time.time() - start, "mean": mean, "scale": scale,
                            "args": vars(args)}, args.checkpoint + ".tmp")
                os.replace(args.checkpoint + ".tmp", args.checkpoint)

    if rank == 0:
        model = model.cpu().eval()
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
    with torch.no_grad():
        want = model(image, size)
    # A model with uncertainty has a second output, `sigma`: standard deviations in the
    # units of `parameters` (normalized targets).
    want = [t.numpy() for t in (want if isinstance(want, tuple) else (want,))]
    names = ["parameters", "sigma"][:len(want)]
    torch.onnx.export(model, (image, size), path, input_names=["image", "size"],
                      output_names=names, opset_version=17, dynamo=False)
    proto = onnx.load(path)
    for k, v in metadata.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = k, v
    onnx.save(proto, path)
    got = ort.InferenceSession(path).run(None, {"image": image.numpy(), "size": size.numpy()})
    err = max(float(np.abs(g - w).max()) for g, w in zip(got, want))
    assert err < 1e-4, err
    check = {"input": "image[y][x] = ((7x + 13y) mod 256) / 255, size = [0.25, 0.25]",
             "output": [float(v) for v in want[0].reshape(-1)]}
    if len(want) > 1:
        check["sigma"] = [float(v) for v in want[1].reshape(-1)]
    with open(os.path.splitext(path)[0] + ".check.json", "w") as f:
        json.dump(check, f, indent=1)
    print(f"wrote {path}; onnxruntime vs torch max difference {err:.2e}", flush=True)


def metadata_for(width, height, mean, scale, backbone, training, letterbox=False):
    return {
        "resize": "letterbox" if letterbox else "squash",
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
                "letterbox": args.letterbox, "uncertainty": args.uncertainty,
                "size_jitter": args.size_jitter,
                "data": [os.path.basename(os.path.normpath(d)) for d in args.data]}
    export_onnx(model, args.out, INPUT_WIDTH, INPUT_HEIGHT,
                metadata_for(INPUT_WIDTH, INPUT_HEIGHT, mean, scale, args.backbone, training,
                             args.letterbox))


if __name__ == "__main__":
    main()
