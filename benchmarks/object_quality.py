"""Quality of procedural instances per category: closedness, parts vs visual, frame checks.

    python benchmarks/object_quality.py [--n 20] [--visual 48 --collision 16]

Prints a markdown table: watertight and single-body fractions, convex part counts, volume ratio
and inside/outside IoU of the union of collision parts against the visual solid.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh
from omegaconf import OmegaConf

from rndf import CATEGORIES
from rndf.objects.generators import generate
from rndf.objects.meshio import manifold_arrays
from rndf.objects.shape import union
from rndf.sdf import signed_distance

CONF = Path(__file__).resolve().parents[1] / "conf" / "category"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--visual", type=int, default=48)
    ap.add_argument("--collision", type=int, default=16)
    args = ap.parse_args()
    print(f"instances per category: {args.n}; segments visual/collision: {args.visual}/{args.collision}\n")
    print("| category | watertight | one body | parts (mean) | volume ratio (min-max) | IoU parts vs visual (min / median) | inside/outside agreement (min) |")
    print("|---|---|---|---|---|---|---|")
    rng_pts = np.random.default_rng(0)
    for c in CATEGORIES:
        ranges = OmegaConf.load(CONF / f"{c}.yaml").generator
        wt, one, parts, ratios, ious, agree = [], [], [], [], [], []
        for seed in range(args.n):
            s = generate(c, ranges, np.random.default_rng(seed), args.visual, args.collision)
            v, f = manifold_arrays(s.visual)
            m = trimesh.Trimesh(v, f, process=False)
            wt.append(m.is_watertight and m.is_winding_consistent)
            one.append(len(s.visual.decompose()) == 1)
            parts.append(len(s.parts))
            ratios.append(union(s.parts).volume() / s.visual.volume())
            pts = rng_pts.uniform(v.min(0) - 0.005, v.max(0) + 0.005, (40000, 3))
            iv = signed_distance(v, f, pts) < 0
            ip = np.zeros(len(pts), bool)
            for part in s.parts:
                pv, pf = manifold_arrays(part)
                ip |= signed_distance(pv, pf, pts) < 0
            ious.append((iv & ip).sum() / (iv | ip).sum())
            agree.append((iv == ip).mean())
        print(f"| {c} | {np.mean(wt):.0%} | {np.mean(one):.0%} | {np.mean(parts):.0f} | "
              f"{min(ratios):.3f}-{max(ratios):.3f} | {min(ious):.3f} / {np.median(ious):.3f} | "
              f"{min(agree):.4f} |")


if __name__ == "__main__":
    main()
