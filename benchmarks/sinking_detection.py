"""Which part of the success check catches a child sunk into its parent: the overlap at the
released pose (this project's `max_penetration`, 5 mm) or the flip test alone (the paper's: the
parent turned over, the child must fall away).

    python benchmarks/sinking_detection.py [--pairs 6] [--depths-cm 0.5,0.75,1,1.5] [--split test]

For each task, `--pairs` oracle placements (test instances i, i), sunk by each depth into the parent
(down for rest_on, towards the mug's body for hang), judged by the evaluation's check. Prints per
depth how many the flip test lets fall away (it would pass them) and the overlap depths measured.
A diagnosis of the check, not a choice of any setting.
"""

from __future__ import annotations

import argparse

import numpy as np

from _release_on_train import config_on_split
from rndf.config_store import to_plain
from rndf.evaluation.runner import evaluation_instances
from rndf.geometry import make_pose, yaw_rotation
from rndf.sim import Scene
from rndf.tasks import check_success
from rndf.tasks.oracle import oracle_relation

TASKS = ("mug_on_rack", "bowl_on_mug", "bottle_in_container")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=6)
    ap.add_argument("--depths-cm", default="0.5,0.75,1,1.5")
    ap.add_argument("--split", default="val")
    args = ap.parse_args()
    depths = [float(d) / 100 for d in args.depths_cm.split(",")]
    print("| task | sunk | flip test passes | overlap at release (mm) | this check passes |")
    print("|---|---|---|---|---|")
    for name in TASKS:
        cfg, task = config_on_split(name, args.split)
        parents, children = evaluation_instances(cfg, "parent"), evaluation_instances(cfg, "child")
        with Scene(to_plain(cfg.scene)) as scene:
            rows = {d: [] for d in depths}
            for i in range(args.pairs):
                parent, child = parents[i % len(parents)], children[i % len(children)]
                rng = np.random.default_rng(i)
                pp = make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (0.5, 0.0, scene.table_top))
                cp = pp @ oracle_relation(scene, parent, child, task.relation, rng)
                into = np.array([0.0, 0.0, -1.0]) if task.relation.kind == "rest_on" else -cp[:3, 0]
                for d in depths:
                    rows[d].append(check_success(scene, parent, child, pp, make_pose(None, d * into) @ cp,
                                                 task.success, relation=task.relation))
        for d, results in rows.items():
            print(f"| {name} | {100 * d:.2f} cm | {sum(r.fell_away for r in results)}/{len(results)} | "
                  f"{', '.join(f'{1000 * r.penetration_m:.1f}' for r in results)} | "
                  f"{sum(r.no_penetration for r in results)}/{len(results)} |")


if __name__ == "__main__":
    main()
