"""How far a relation may miss and still pass the success check: the oracle placement of an
evaluation trial's pair, shifted in the parent's frame, judged by the evaluation's check.

    python benchmarks/placement_tolerance.py --task bowl_on_mug --trials 0,12,2,5 [--split test --seed 123]

For each trial index (the same pair and poses as `pipelines.evaluate` with that seed and split,
upright), the oracle's relative pose is shifted by each offset (centimetres, parent frame: x, y
horizontal; the second block also 4 mm up, the typical height error of a prediction) and judged.
Prints one row per trial: `dx,dy,dz: ok|F` and the settled tilt in degrees. A diagnosis of the
task's physics, not a choice of any setting.
"""

from __future__ import annotations

import argparse

import numpy as np

from _release_on_train import config_on_split
from rndf.config_store import to_plain
from rndf.evaluation.runner import evaluation_instances
from rndf.evaluation.relational import judge_relation, trial_setup
from rndf.geometry import make_pose
from rndf.io import rng_for
from rndf.sim import Scene
from rndf.tasks.oracle import oracle_relation

OFFSETS_CM = [(0, 0), (1, 0), (0, 1), (1.5, 0), (0, 1.5), (2, 0), (0, 2), (-2, 0), (0, -2)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="bowl_on_mug")
    ap.add_argument("--trials", default="0,1,2,3")
    ap.add_argument("--split", default="val")
    ap.add_argument("--seed", type=int, default=123)
    ap.add_argument("--heights-mm", default="0,4")
    args = ap.parse_args()
    cfg, task = config_on_split(args.task, args.split)
    parents, children = evaluation_instances(cfg, "parent"), evaluation_instances(cfg, "child")
    scene_cfg = to_plain(cfg.scene)
    heights = [float(h) / 1000 for h in args.heights_mm.split(",")]
    print("| trial | parent | child | " + " | ".join(f"{dx:g},{dy:g},{1000 * dz:g}mm" for dz in heights
                                                     for dx, dy in OFFSETS_CM) + " |")
    print("|---" * (3 + len(heights) * len(OFFSETS_CM)) + "|")
    with Scene(scene_cfg) as scene, Scene(scene_cfg, table=False) as free:
        for i in (int(v) for v in args.trials.split(",")):
            setup = trial_setup(scene, "upright", parents, children, rng_for(args.seed, "evaluate", task.name, "upright", i))
            rel = oracle_relation(free, setup.parent, setup.child, task.relation, np.random.default_rng(0))
            cells = []
            for dz in heights:
                for dx, dy in OFFSETS_CM:
                    shift = make_pose(None, (dx / 100, dy / 100, dz))
                    T_B = setup.parent_pose @ shift @ rel @ np.linalg.inv(setup.child_pose)
                    r = judge_relation(scene, task, setup, T_B).to_dict()
                    cells.append(f"{'ok' if r['success'] else 'F'} {r.get('upright_angle_deg', 0.0):.0f}")
            print(f"| {i} | {setup.parent.name} | {setup.child.name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
