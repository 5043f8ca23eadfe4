"""How well an NDF's part head knows where a semantic frame is, on unseen test instances.

    python benchmarks/part_head_accuracy.py models/ndf_container.ckpt [--frame floor]

Each test instance is observed (the gate's cameras, 1,000 points) upright and in a uniformly random
orientation (`rndf.evaluation.keypoints`), `--draws` times; the head's predicted distance to the frame
is compared with the true one on a square grid (+-`--half-width` m, 17 x 17) through the frame's
origin, perpendicular to its axis (for the container's floor: the floor plane). Printed per pose
mode: the mean absolute error on the grid, the error at the frame's origin, how far the grid
minimum of the predicted distance lies from the origin (median, p90; the grid spacing limits it),
and for an offset head (`model.part_offset`) the distance from the median of the points' predicted
frame positions (query + offset) to the origin.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from rndf.evaluation.keypoints import in_air_pose, observe_cloud, upright_pose
from rndf.geometry import transform_points
from rndf.models import load_ndf
from rndf.objects.instance import list_instances
from rndf.sim import Scene

ROOT = Path(__file__).resolve().parents[1]


def plane_grid(axis: np.ndarray, half_width: float, n: int = 17) -> np.ndarray:
    """(n*n, 3) offsets on a square grid perpendicular to `axis`."""
    axis = axis / np.linalg.norm(axis)
    u = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    g = np.linspace(-half_width, half_width, n)
    a, b = (m.ravel() for m in np.meshgrid(g, g))
    return a[:, None] * u + b[:, None] * v


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--frame", default=None, help="a name in part_frames (default: the head's first)")
    ap.add_argument("--draws", type=int, default=3)
    ap.add_argument("--half-width", type=float, default=0.04)
    ap.add_argument("--objects-dir", type=Path, default=ROOT / "data" / "objects")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    ndf = load_ndf(args.checkpoint)
    if not ndf.cfg.part_head:
        raise SystemExit(f"{args.checkpoint} has no part head (model.part_head=0)")
    # the frames the head was trained on, in its output order: the checkpoint's own config
    frames = list(ndf.metadata["config"]["category"]["part_frames"])
    frame = args.frame or frames[0]
    if frame not in frames:
        raise SystemExit(f"--frame {frame}: not one of the checkpoint's category.part_frames {frames}")
    k = frames.index(frame)
    instances = list_instances(args.objects_dir / ndf.category, "val")
    scene_cfg = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "scene" / "reference.yaml"))
    rng = np.random.default_rng(0)
    rows = {"upright": [], "random pose": []}
    with Scene(scene_cfg) as scene:
        for _ in range(args.draws):
            for inst in instances:
                origin, axis = inst.frame(frame)
                grid = plane_grid(np.asarray(axis, float), args.half_width)
                true = np.linalg.norm(grid, axis=1)
                for mode in rows:
                    pose = (upright_pose(rng, scene.table_top) if mode == "upright"
                            else in_air_pose(rng, inst, scene.table_top))
                    body = scene.add_object(inst, pose, fixed=True)
                    cloud = observe_cloud(scene, body, 1000, rng)
                    scene.remove(body)
                    q = torch.tensor(transform_points(pose, grid + origin)[None], dtype=torch.float32)
                    with torch.no_grad():
                        enc = ndf.encode(torch.tensor(cloud[None], dtype=torch.float32))
                        acts = ndf.decode(enc, q)[1]
                        unit = float(enc.unit[0, 0, 0])
                        d = ndf.part_from(enc, q, acts)[0, :, k].numpy() * unit
                        vote = np.nan
                        if ndf.cfg.part_offset:
                            found = q[0].numpy() + ndf.part_offsets_from(enc, q, acts)[0, :, k].numpy() * unit
                            vote = np.linalg.norm(np.median(found, 0) - transform_points(pose, origin[None])[0])
                    rows[mode].append((np.abs(d - true).mean(), d[np.argmin(true)],
                                       true[np.argmin(d)], vote))
    print(f"{args.checkpoint.name}: {ndf.category} {frame}, {len(instances)} test instances x {args.draws} draws, "
          f"grid +-{100 * args.half_width:.0f} cm\n")
    print("| pose | mean abs error | predicted at the origin | grid minimum from the origin: median (p90) | offset vote from the origin |")
    print("|---|---|---|---|---|")
    for mode, r in rows.items():
        r = 100 * np.array(r)
        vote = "-" if np.isnan(r[:, 3]).all() else f"{np.median(r[:, 3]):.2f} cm"
        print(f"| {mode} | {r[:, 0].mean():.2f} cm | {np.median(r[:, 1]):.2f} cm | "
              f"{np.median(r[:, 2]):.2f} ({np.percentile(r[:, 2], 90):.2f}) cm | {vote} |")


if __name__ == "__main__":
    main()
