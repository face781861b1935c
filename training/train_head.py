"""Train the lens head: a small network that reads the radial distortion from the image's
lines (`brown_conrady::refine::LensReading::features`) beside the main network's own
prediction, and export it to ONNX for `brown_conrady::estimator` (tract).

    python3 training/train_head.py --data DIR [DIR ...] --base models/dbc-compact.onnx \
        --out models/dbc-lens-head.onnx

Each DIR holds `labels.jsonl` (the `generate` example) and `lens.jsonl` (the
`lens_features` example, run with the same main model). The head keeps the main network's
H-FOV, tangential terms and principal point, and replaces k1, k2 and k3 with its own: it
regresses the radial profile (how far a point at 0.5, 0.75 and 1 of the corner's radius
moves, as a share of its radius), which is what bends lines and what the same lens gives
whatever the focal length it is written with, then converts it back with the main
network's H-FOV. A second output is the standard deviation of each parameter (Gaussian
negative log-likelihood with the means held fixed, as train.py), a third that of each of
the three profile values.
"""

import argparse
import json
import math
import os

import numpy as np
import onnx
import torch
import torch.nn as nn
import torch.nn.functional as F

from labels import targets_of
from train import (HFOV_RANGE_RAD, LOG_SIGMA_RANGE, PROFILE_RADII, SIZE_SCALE,
                   corner_powers, profile_matrix)

READING = "lines-v1"
LENS_FEATURES = 21


def base_normalization(path):
    """target_mean and target_scale of the main model's metadata."""
    meta = {p.key: p.value for p in onnx.load(path).metadata_props}
    return (np.array(json.loads(meta["target_mean"])),
            np.array(json.loads(meta["target_scale"])), meta)


def load(dirs):
    """Per image: the main network's parameters and sigmas (de-normalized), the size, the
    lens features, the truth's paper targets and split."""
    rows = []
    for d in dirs:
        with open(os.path.join(d, "labels.jsonl")) as f:
            labels = [json.loads(l) for l in f if l.strip()]
        with open(os.path.join(d, "lens.jsonl")) as f:
            lens = [json.loads(l) for l in f if l.strip()]
        if len(labels) != len(lens):
            raise SystemExit(f"{d}: {len(labels)} labels but {len(lens)} lens lines")
        for label, reading in zip(labels, lens):
            if label["file"] != reading["file"]:
                raise SystemExit(f"{d}: {label['file']} against {reading['file']}")
            rows.append((reading["base"], reading["base_sigma"],
                         (label["width"], label["height"]), reading["features"],
                         targets_of(label), label["split"]))
    base, sigma, size, feats, truth, split = zip(*rows)
    f32 = lambda v: torch.tensor(np.array(v), dtype=torch.float32)
    return f32(base), f32(sigma), f32(size), f32(feats), f32(truth), np.array(split)


class LensHead(nn.Module):
    """normalized main outputs, size, lens features -> normalized parameters, sigmas."""

    def __init__(self, mean, scale, profile_mean, profile_scale, hidden=64):
        super().__init__()
        for name, v in [("mean", mean), ("scale", scale), ("profile_mean", profile_mean),
                        ("profile_scale", profile_scale),
                        ("mix", profile_matrix()), ("unmix", np.linalg.inv(profile_matrix()))]:
            self.register_buffer(name, torch.tensor(np.asarray(v), dtype=torch.float32))
        self.net = nn.Sequential(nn.Linear(LENS_FEATURES + 6, hidden), nn.ReLU(),
                                 nn.Linear(hidden, hidden), nn.ReLU(),
                                 nn.Linear(hidden, 6))

    def powers(self, hfov, size):
        aspect = (size[:, 1] / size[:, 0]) * (SIZE_SCALE[1] / SIZE_SCALE[0])
        return corner_powers(hfov, aspect), aspect

    def raw(self, params, size, lens):
        """The normalized profile, then its log standard deviations."""
        p = params * self.scale + self.mean
        hfov = p[:, 0].clamp(*HFOV_RANGE_RAD)
        powers, aspect = self.powers(hfov, size)
        profile = (p[:, 1:4] * powers[:, 1:4]) @ self.mix.T
        x = torch.cat([lens, (profile - self.profile_mean) / self.profile_scale,
                       torch.log(size), aspect[:, None]], dim=1)
        return self.net(x)

    def forward(self, params, sigma, size, lens):
        out = self.raw(params, size, lens)
        p = params * self.scale + self.mean
        s = sigma * self.scale
        hfov = p[:, 0].clamp(*HFOV_RANGE_RAD)
        powers, _ = self.powers(hfov, size)
        profile = out[:, :3] * self.profile_scale + self.profile_mean
        effects = profile @ self.unmix.T
        k = effects / powers[:, 1:4]
        values = torch.cat([p[:, :1], k, p[:, 4:]], dim=1)
        sd_profile = torch.exp(out[:, 3:].clamp(*LOG_SIGMA_RANGE)) * self.profile_scale
        sd_effects = torch.sqrt((sd_profile ** 2) @ (self.unmix ** 2).T)
        exponents = torch.tensor([2.0, 4.0, 6.0])
        through_fov = k * exponents * (s[:, :1] / torch.sin(hfov)[:, None])
        sd_k = torch.sqrt((sd_effects / powers[:, 1:4]) ** 2 + through_fov ** 2)
        sds = torch.cat([s[:, :1], sd_k, s[:, 4:]], dim=1)
        # The profile's own standard deviations (shares of each radius): sd_profile[:, 2]
        # is that of the corner's displacement, which the estimator reports as its
        # expected error.
        return (values - self.mean) / self.scale, sds / self.scale, sd_profile


class LensHeadEnsemble(LensHead):
    """Members trained apart (different seeds) as one head: the mean of their profiles,
    and the standard deviation of the mixture (their mean variance plus the variance of
    their means)."""

    def __init__(self, members):
        first = members[0]
        super().__init__(first.mean.numpy(), first.scale.numpy(), first.profile_mean.numpy(),
                         first.profile_scale.numpy(), hidden=1)
        del self.net
        self.members = nn.ModuleList(members)

    def raw(self, params, size, lens):
        outs = torch.stack([m.raw(params, size, lens) for m in self.members])
        mu = outs[:, :, :3]
        var = torch.exp(2 * outs[:, :, 3:].clamp(*LOG_SIGMA_RANGE))
        mixture = var.mean(0) + mu.var(0, unbiased=False)
        return torch.cat([mu.mean(0), 0.5 * torch.log(mixture)], dim=1)


def profile_of(targets, size):
    """The radial profile of paper targets [hfov, k1, k2, k3, ...] at size (w, h)."""
    aspect = size[:, 1] / size[:, 0]
    powers = corner_powers(targets[:, 0], aspect)
    return (targets[:, 1:4] * powers[:, 1:4]) @ torch.tensor(profile_matrix(),
                                                             dtype=torch.float32).T


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", nargs="+", required=True)
    ap.add_argument("--base", default="models/dbc-compact.onnx")
    ap.add_argument("--out", default="models/dbc-lens-head.onnx")
    ap.add_argument("--epochs", type=int, default=300)
    ap.add_argument("--lr", type=float, default=3e-3)
    ap.add_argument("--weight-decay", type=float, default=1e-3)
    ap.add_argument("--hidden", type=int, default=64)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--ensemble", type=int, default=1,
                    help="members trained with seeds seed, seed + 1, ... and shipped as one")
    args = ap.parse_args()
    torch.set_num_threads(2)
    mean, scale, base_meta = base_normalization(args.base)
    base, sigma, size, feats, truth, split = load(args.data)
    size_n = size / torch.tensor(SIZE_SCALE)
    norm = lambda v: (v - torch.tensor(mean, dtype=torch.float32)) / torch.tensor(
        scale, dtype=torch.float32)
    params_n, sigma_n = norm(base), sigma / torch.tensor(scale, dtype=torch.float32)
    target = profile_of(truth, size)
    train = torch.tensor(split == "train")
    val = torch.tensor(split == "val")
    test = torch.tensor(split == "test")
    pm = target[train].mean(0).numpy()
    ps = target[train].std(0).numpy()
    y = (target - torch.tensor(pm)) / torch.tensor(ps)
    idx = torch.nonzero(train).flatten()

    def loss_of(out, y):
        mu, log_sigma = out[:, :3], out[:, 3:].clamp(*LOG_SIGMA_RANGE)
        z2 = (y - mu.detach()) ** 2 * torch.exp(-2 * log_sigma)
        return F.mse_loss(mu, y) + (log_sigma + 0.5 * z2).mean()

    def trained(seed):
        torch.manual_seed(seed)
        model = LensHead(mean, scale, pm, ps, args.hidden)
        opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=args.weight_decay)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, args.epochs)
        gen = torch.Generator().manual_seed(seed)
        for epoch in range(args.epochs):
            model.train()
            perm = idx[torch.randperm(len(idx), generator=gen)]
            for b in perm.split(128):
                opt.zero_grad()
                loss = loss_of(model.raw(params_n[b], size_n[b], feats[b]), y[b])
                loss.backward()
                opt.step()
            sched.step()
            if epoch % 50 == 49 or epoch == args.epochs - 1:
                model.eval()
                with torch.no_grad():
                    out = model.raw(params_n[val], size_n[val], feats[val])
                    mse = F.mse_loss(out[:, :3], y[val]).item()
                print(f"seed {seed}, epoch {epoch + 1}: val profile MSE {mse:.4f} "
                      "(1 = the constant mean)")
        return model.eval()

    members = [trained(args.seed + i) for i in range(args.ensemble)]
    model = members[0] if len(members) == 1 else LensHeadEnsemble(members).eval()
    with torch.no_grad():
        for name, mask in [("val", val), ("test", test)]:
            out = model.raw(params_n[mask], size_n[mask], feats[mask])
            pred = out[:, :3] * torch.tensor(ps) + torch.tensor(pm)
            sd = torch.exp(out[:, 3:].clamp(*LOG_SIGMA_RANGE)) * torch.tensor(ps)
            hfov_b = base[mask][:, 0]
            base_profile = profile_of(base[mask], size[mask])
            err = (pred[:, 2] - target[mask][:, 2]).abs()
            err_base = (base_profile[:, 2] - target[mask][:, 2]).abs()
            err_none = target[mask][:, 2].abs()
            within = ((pred - target[mask]).abs() <= sd).float().mean(0)
            within2 = ((pred - target[mask]).abs() <= 2 * sd).float().mean(0)
            print(f"{name}: {int(mask.sum())} images; corner profile error, median / mean: "
                  f"head {err.median():.4f} / {err.mean():.4f}, main network "
                  f"{err_base.median():.4f} / {err_base.mean():.4f}, none "
                  f"{err_none.median():.4f} / {err_none.mean():.4f}; within 1 / 2 sd "
                  f"{within.numpy().round(2)} / {within2.numpy().round(2)}; "
                  f"main H-FOV median {math.degrees(hfov_b.median()):.1f}°")
    export(model, args, mean, scale)


def export(model, args, mean, scale):
    example = (torch.zeros(1, 8), torch.ones(1, 8), torch.ones(1, 2),
               torch.zeros(1, LENS_FEATURES))
    torch.onnx.export(model, example, args.out, input_names=["params", "sigma", "size", "lens"],
                      output_names=["params", "sigma", "profile_sigma"], opset_version=17, dynamo=False)
    m = onnx.load(args.out)
    meta = {"reading": READING, "lens_features": str(LENS_FEATURES),
            "target_mean": json.dumps(list(map(float, mean))),
            "target_scale": json.dumps(list(map(float, scale))),
            "training": json.dumps({"data": args.data, "epochs": args.epochs, "lr": args.lr,
                                    "hidden": args.hidden, "seed": args.seed,
                                    "ensemble": args.ensemble})}
    for k, v in meta.items():
        p = m.metadata_props.add()
        p.key, p.value = k, v
    onnx.save(m, args.out)
    print(f"wrote {args.out} ({os.path.getsize(args.out)} bytes)")
    # PyTorch's outputs on a fixed input, for tests/estimator.rs to check tract against.
    params, sigma, size, lens = check_input()
    with torch.no_grad():
        out, sd, profile_sd = model(params, sigma, size, lens)
    check = os.path.splitext(args.out)[0] + ".check.json"
    with open(check, "w") as f:
        json.dump({"output": out[0].tolist(), "sigma": sd[0].tolist(),
                   "profile_sigma": profile_sd[0].tolist()}, f)
    print(f"wrote {check}")


def check_input():
    """The fixed input of the check file (as `tests/estimator.rs` builds it): params
    0.1·i − 0.3, sigma 0.5 + 0.1·i, size (2/3, 2/3), lens ((7·i) mod 11)/10 − 0.5."""
    i8 = torch.arange(8, dtype=torch.float32)[None]
    lens = ((torch.arange(LENS_FEATURES)[None] * 7) % 11).float() / 10 - 0.5
    return 0.1 * i8 - 0.3, 0.5 + 0.1 * i8, torch.full((1, 2), 2.0 / 3.0), lens


if __name__ == "__main__":
    main()
