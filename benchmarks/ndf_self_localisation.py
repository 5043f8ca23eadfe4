"""Localise a query set on the very cloud its target descriptors came from.

    python benchmarks/ndf_self_localisation.py --checkpoint CKPT [--category mug]

The easiest case there is: one rendered test instance, the target taken at a semantic frame of
that same cloud, 10 random inits, 150 iterations. Prints each init's final distance to the frame
and its loss, and the descriptor L1 for pure shifts of the query set. A field that cannot solve
this (inits far from the frame with losses as low as the near ones) is ambiguous, e.g. nearly a
function of the distance to the cloud centre.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from rndf.evaluation.keypoints import GATE_FRAMES
from rndf.geometry import make_pose, yaw_rotation
from rndf.inference.localize import localize_frame
from rndf.models import load_ndf
from rndf.objects.instance import list_instances
from rndf.sim import Scene, cameras_from_config

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", type=Path, required=True)
    ap.add_argument("--objects-dir", type=Path, default=ROOT / "data" / "objects")
    ap.add_argument("--iters", type=int, default=150)
    args = ap.parse_args()
    torch.set_num_threads(2)
    ndf = load_ndf(args.checkpoint)
    inst = list_instances(args.objects_dir / ndf.category, "val")[0]
    scene_cfg = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "scene" / "reference.yaml"))
    rng = np.random.default_rng(0)
    with Scene(scene_cfg) as scene:
        pose = make_pose(yaw_rotation(0.3), (0.5, 0, scene.table_top))
        body = scene.add_object(inst, pose, fixed=True)
        cloud = scene.observe(cameras_from_config(scene.cfg["cameras"]), [body])[body]
    cloud = cloud[rng.choice(len(cloud), 1000, replace=False)]
    points = torch.tensor(cloud[None], dtype=torch.float32)
    print(f"{args.checkpoint}, {inst.name}\n")
    print("| frame | init distances to the frame (mm) | init losses (1e-3) | L1 at 0 / 1 / 2 / 4 cm shift (1e-3) |")
    print("|---|---|---|---|")
    for frame in GATE_FRAMES[ndf.category]:
        origin = pose[:3, :3] @ inst.frame(frame)[0] + pose[:3, 3]
        query = rng.normal(size=(500, 3)) * 0.015
        query -= query.mean(0)
        with torch.no_grad():
            target = ndf.descriptors(points, torch.tensor((query + origin)[None], dtype=torch.float32))[0]
        res = localize_frame(ndf, cloud, query, target, n_inits=10, n_iters=args.iters, seed=1)
        dist = np.linalg.norm(res.init_poses[:, :3, 3] - origin, axis=1)
        order = np.argsort(res.init_losses)
        shifts = []
        for off in (0.0, 0.01, 0.02, 0.04):
            dirs = rng.normal(size=(8, 3))
            dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
            X = torch.tensor(query[None] + origin + off * dirs[:, None, :], dtype=torch.float32)
            with torch.no_grad():
                d = ndf.descriptors(points.expand(8, -1, -1), X)
            shifts.append((d - target).abs().mean().item())
        print(f"| {frame} | {' '.join(f'{1000 * v:.0f}' for v in dist[order])} | "
              f"{' '.join(f'{1000 * v:.2f}' for v in res.init_losses[order])} | "
              f"{' / '.join(f'{1000 * v:.2f}' for v in shifts)} |")
    print("\n(inits sorted by loss; the first is the one localize_frame returns)")


if __name__ == "__main__":
    main()
