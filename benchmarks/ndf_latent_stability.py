"""How much of an NDF latent is shape and how much is sampling noise.

    python benchmarks/ndf_latent_stability.py [--checkpoint models/ndf_mug.ckpt | --model default]
                                              [--category mug] [--seeds 3]

A descriptor field can only transfer keypoints if the latent Z of a cloud depends on the shape,
not on which 1000 points were drawn from it. For clouds rendered by the reference cameras from
test instances this prints, for Z normalised by its RMS vector norm:

- raw |z|: the mean norm of the latent vectors before normalisation (input in model units, ~1);
- resample: relative difference between the latents of two random 1000-point subsets of one cloud;
- view: the same instance at another yaw and position, after rotating the first latent;
- other instance: two different instances in the same pose;
- spread at N points: relative spread of Z over 4 subsets of N points of one cloud.

A usable encoder has resample and view well below other-instance. With `--model` a fresh
(untrained) model is measured, averaged over `--seeds` initialisations.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from rndf.geometry import make_pose, yaw_rotation
from rndf.models import NDF, NDFConfig, load_ndf
from rndf.objects.instance import list_instances
from rndf.sim import Scene, cameras_from_config

ROOT = Path(__file__).resolve().parents[1]


def rendered_clouds(category_dir: Path) -> dict:
    inst = list_instances(category_dir, "val")
    scene_cfg = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "scene" / "reference.yaml"))
    out = {}
    with Scene(scene_cfg) as scene:
        for key, (i, yaw, y) in {"a": (0, 0.3, 0.0), "a_view": (0, 2.0, 0.02), "b": (1, 0.3, 0.0),
                                 "c": (2, 0.3, 0.0)}.items():
            body = scene.add_object(inst[i], make_pose(yaw_rotation(yaw), (0.5, y, scene.table_top)),
                                    fixed=True)
            out[key] = scene.observe(cameras_from_config(scene.cfg["cameras"]), [body])[body]
            scene.remove(body)
    return out


def measure(ndf: NDF, clouds: dict) -> dict:
    def latent(cloud, seed, n=1000):
        pts = cloud[np.random.default_rng(seed).choice(len(cloud), n, replace=False)]
        with torch.no_grad():
            centre, unit = ndf.frame(torch.tensor(pts[None], dtype=torch.float32))
            z = ndf.encoder((torch.tensor(pts[None], dtype=torch.float32) - centre) / unit)[0].numpy()
        return z, z / np.sqrt((z ** 2).sum(0).mean())

    def rel(a, b):
        return float(np.linalg.norm(a - b) / np.linalg.norm(a))

    raw, za = latent(clouds["a"], 1)
    r_view = yaw_rotation(2.0) @ yaw_rotation(0.3).T
    out = {"raw_norm": float(np.linalg.norm(raw, axis=0).mean()),
           "resample": rel(za, latent(clouds["a"], 2)[1]),
           "view": rel(r_view @ za, latent(clouds["a_view"], 3)[1]),
           "other_instance": 0.5 * (rel(za, latent(clouds["b"], 4)[1]) + rel(za, latent(clouds["c"], 5)[1]))}
    for n in (500, 1000, 2000, 4000):
        zs = np.stack([latent(clouds["a"], 10 + s, min(n, len(clouds["a"])))[0] for s in range(4)])
        mean = zs.mean(0)
        out[f"spread_{n}"] = float(np.linalg.norm(zs - mean) / np.linalg.norm(mean) / 2)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", type=Path, default=None)
    ap.add_argument("--model", default=None, help="a conf/model name: measure fresh models")
    ap.add_argument("--category", default="mug")
    ap.add_argument("--objects-dir", type=Path, default=ROOT / "data" / "objects")
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(2)
    if (args.checkpoint is None) == (args.model is None):
        raise SystemExit("give exactly one of --checkpoint and --model")
    if args.checkpoint is not None:
        ndf = load_ndf(args.checkpoint)
        results = [measure(ndf, rendered_clouds(args.objects_dir / ndf.category))]
        label = str(args.checkpoint)
    else:
        cfg = NDFConfig.from_dict(dict(OmegaConf.load(ROOT / "conf" / "model" / f"{args.model}.yaml")))
        clouds = rendered_clouds(args.objects_dir / args.category)
        results = []
        for seed in range(args.seeds):
            torch.manual_seed(seed)
            results.append(measure(NDF(cfg).eval(), clouds))
        label = f"fresh model={args.model}, {args.seeds} seeds"
    keys = list(results[0])
    mean = {k: float(np.mean([r[k] for r in results])) for k in keys}
    print(f"{label}\n")
    print("| " + " | ".join(keys) + " |")
    print("|" + "---|" * len(keys))
    print("| " + " | ".join(f"{mean[k]:.3g}" for k in keys) + " |")


if __name__ == "__main__":
    main()
