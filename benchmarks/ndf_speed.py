"""NDF speed: one training step and one localisation iteration, at paper and default sizes.

    python benchmarks/ndf_speed.py [--repeats 3]

Training step: batch 16 x 1000 points x 1500 queries at paper size (the reference figure on this
CPU is about 24 s); batch and sizes of the default profile at default size. Localisation
iteration: 10 inits x 500 queries with gradients to the poses (reference: about 0.29 s).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from rndf.inference import localize_frame
from rndf.inference.so3 import so3_exp
from rndf.models import NDF, NDFConfig
from rndf.models.lit import sdf_loss

CONF = Path(__file__).resolve().parents[1] / "conf"


def train_step_seconds(cfg: NDFConfig, batch: int, n_points: int, n_query: int, repeats: int) -> float:
    torch.manual_seed(0)
    ndf = NDF(cfg)
    opt = torch.optim.Adam(ndf.parameters(), 1e-4)
    P = torch.randn(batch, n_points, 3) * 0.05
    X = torch.randn(batch, n_query, 3) * 0.05
    s = torch.randn(batch, n_query) * 0.01
    times = []
    for _ in range(repeats + 1):
        t0 = time.perf_counter()
        enc = ndf.encode(P)
        pred, _ = ndf.decode(enc, X)
        loss = sdf_loss(pred, s / enc.unit[..., 0], 3.0)
        opt.zero_grad()
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t0)
    return float(np.median(times[1:]))


def localisation_iter_seconds(cfg: NDFConfig, n_iters: int = 10) -> tuple[float, float]:
    """(fused objective as in localize_frame, plain autograd through the descriptors) s / iter."""
    torch.manual_seed(0)
    ndf = NDF(cfg).eval()
    rng = np.random.default_rng(0)
    cloud, query = rng.normal(size=(1000, 3)) * 0.05, rng.normal(size=(500, 3)) * 0.025
    target = ndf.descriptors(torch.tensor(cloud[None], dtype=torch.float32),
                             torch.tensor(query[None], dtype=torch.float32))[0].detach()
    localize_frame(ndf, cloud, query, target, n_iters=2)  # warm-up
    t0 = time.perf_counter()
    localize_frame(ndf, cloud, query, target, n_inits=10, n_iters=n_iters)
    fused = (time.perf_counter() - t0) / n_iters

    # the same iteration with autograd through the concatenated, normalised descriptors
    for p in ndf.parameters():
        p.requires_grad_(False)
    enc = ndf.encode(torch.tensor(cloud[None], dtype=torch.float32)).expand(10)
    q = torch.tensor(query, dtype=torch.float32)
    w = torch.tensor(rng.normal(size=(10, 3)), dtype=torch.float32, requires_grad=True)
    t = torch.zeros(10, 3, requires_grad=True)
    opt = torch.optim.Adam([w, t], lr=1e-2)
    times = []
    for _ in range(n_iters + 1):
        t0 = time.perf_counter()
        X = q @ so3_exp(w).transpose(1, 2) + t[:, None, :]
        losses = (ndf.descriptors_from(enc, X) - target).abs().mean(dim=(1, 2))
        opt.zero_grad()
        losses.sum().backward()
        opt.step()
        times.append(time.perf_counter() - t0)
    return fused, float(np.mean(times[1:]))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(2)
    default = OmegaConf.load(CONF / "profile" / "default.yaml").train_ndf
    rows = [("paper", NDFConfig.from_dict(dict(OmegaConf.load(CONF / "model" / "paper.yaml"))), 16, 1000, 1500),
            ("default", NDFConfig.from_dict(dict(OmegaConf.load(CONF / "model" / "default.yaml"))),
             default.batch_size, default.n_points, default.n_query)]
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads\n")
    print("| model | params | train step (batch x points x queries) | s / step "
          "| s / localisation iter (10 x 500), fused | ..., plain autograd | ratio |")
    print("|---|---|---|---|---|---|---|")
    for name, cfg, b, n, q in rows:
        n_params = sum(p.numel() for p in NDF(cfg).parameters())
        step = train_step_seconds(cfg, b, n, q, args.repeats)
        fused, plain = localisation_iter_seconds(cfg)
        print(f"| {name} | {n_params:,} | {b} x {n} x {q} | {step:.2f} | {fused:.3f} | {plain:.3f} "
              f"| {plain / fused:.2f}x |")


if __name__ == "__main__":
    main()
