"""How much an NDF's descriptors of one object part change between two views of the object.

    python benchmarks/ndf_view_disagreement.py --checkpoint models/ndf_bottle.ckpt [more.ckpt ...]
                                               [--pairs 20] [--seed 0]

The keypoint gate matches descriptors of a part of instance A (upright, rendered by the reference
cameras) against instance B in a random orientation in the air. With B = A (the same shape) any
mismatch is view dependence. For each of `--pairs` test instances and each gate frame this takes
the gate's query set (a Gaussian of std 1.5 cm around the frame, fixed to the object) and renders
the instance as the gate does, upright (random yaw) and in a random orientation, then compares the
descriptors of the same object points under the two views with the descriptor change caused by
moving each query 1 cm in a random direction within the first view (mean L1 distances, as
localisation scores them):

- `view_cm`: view change / 1-cm change, for the full descriptor (the normalised activations and
  the weighted canonical head): the view's disagreement expressed as the displacement that would
  cause it (a linear estimate; the gate's error is what the optimiser makes of it);
- `view_cm_activations`: the same for the normalised activations alone;
- `spread_activations`: the mean squared distance between two queries' normalised activations
  (a collapse check: near 0 means all descriptors alike).

Every checkpoint sees the same instances, poses, clouds and queries.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from omegaconf import OmegaConf

from rndf.evaluation.keypoints import GATE_FRAMES, in_air_pose, observe_cloud, upright_pose
from rndf.geometry import transform_points
from rndf.models import load_ndf
from rndf.objects.instance import list_instances
from rndf.sim import Scene

ROOT = Path(__file__).resolve().parents[1]


def views(category_dir: Path, frames: list[str], pairs: int, seed: int, n_points: int = 1000) -> list[dict]:
    """Per pair: the two clouds, and per frame the object-fixed query set in each view's world frame."""
    inst = list_instances(category_dir, "val")
    scene_cfg = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "scene" / "reference.yaml"))
    rng = np.random.default_rng(seed)
    out = []
    with Scene(scene_cfg) as scene:
        top = scene.table_top
        for k in range(pairs):
            obj = inst[k % len(inst)]
            in_air = in_air_pose(rng, obj, top)
            poses = [upright_pose(rng, top), in_air]
            clouds = []
            for pose in poses:
                body = scene.add_object(obj, pose, fixed=True)
                clouds.append(observe_cloud(scene, body, n_points, rng))
                scene.remove(body)
            shift = F.normalize(torch.tensor(rng.normal(size=(500, 3))), dim=-1).numpy() * 0.01
            queries = {}
            for frame in frames:
                local = obj.frame(frame)[0] + rng.normal(size=(500, 3)) * 0.015
                queries[frame] = [transform_points(p, local) for p in poses]
            out.append({"instance": obj.name, "clouds": clouds, "queries": queries,
                        "shift": shift})
    return out


def measure(ndf, data: list[dict], frames: list[str]) -> dict:
    def desc(cloud, query):
        with torch.no_grad():
            pts = torch.tensor(cloud[None], dtype=torch.float32)
            q = torch.tensor(query[None], dtype=torch.float32)
            enc = ndf.encode(pts)
            _, acts = ndf.decode(enc, q)
            return ndf.descriptors_from(enc, q)[0], F.normalize(torch.cat(acts, -1), dim=-1)[0]

    out = {}
    for frame in frames:
        full, act, spread = [], [], []
        for d in data:
            qa, qb = d["queries"][frame]
            fa, aa = desc(d["clouds"][0], qa)
            fb, ab = desc(d["clouds"][1], qb)
            fs, as_ = desc(d["clouds"][0], qa + d["shift"])
            full.append(((fa - fb).abs().sum(-1).mean() / (fa - fs).abs().sum(-1).mean()).item())
            act.append(((aa - ab).abs().sum(-1).mean() / (aa - as_).abs().sum(-1).mean()).item())
            spread.append((aa - aa.roll(1, 0)).square().sum(-1).mean().item())
        out[frame] = {"view_cm": float(np.median(full)), "view_cm_activations": float(np.median(act)),
                      "spread_activations": float(np.mean(spread))}
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", type=Path, nargs="+", required=True)
    ap.add_argument("--objects-dir", type=Path, default=ROOT / "data" / "objects")
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    ndfs = [load_ndf(p) for p in args.checkpoint]
    category = ndfs[0].category
    if any(n.category != category for n in ndfs):
        raise SystemExit("all checkpoints must be of one category (the same views are compared)")
    frames = GATE_FRAMES[category]
    data = views(args.objects_dir / category, frames, args.pairs, args.seed)
    print(f"{category}, {args.pairs} test views, medians over pairs\n")
    print("| checkpoint | frame | view_cm | view_cm_activations | spread_activations |")
    print("|---|---|---|---|---|")
    for path, ndf in zip(args.checkpoint, ndfs):
        for frame, m in measure(ndf, data, frames).items():
            print(f"| {path} | {frame} | {m['view_cm']:.3g} | {m['view_cm_activations']:.3g} | "
                  f"{m['spread_activations']:.3g} |")


if __name__ == "__main__":
    main()
