"""Success of the EBM refinement against its test-time settings, on TRAIN instances only.

    python benchmarks/refine_sweep.py --task mug_on_rack --settings 8:1,8:0.5,8:0.25,4:0.5 --trials 10

`eval.refine.steps` and `eval.refine.gain_scale` are chosen here, never on the test split. Each
trial poses a random pair of train instances as an evaluation trial does (own seed stream,
`refine_sweep`), localises once with the evaluation's settings (R-NDF's T_B), then refines that
T_B with every `steps:gain_scale` setting and judges each pose with the evaluation's success
check (`0:0` is R-NDF alone). Prints a markdown table: success and failures per criterion.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
import torch

from _release_on_train import release_on_train
from rndf.config_store import settings_of, to_plain
from rndf.evaluation.relational import judge_relation, observe_pair, trial_setup
from rndf.inference.refine import EnergyRefiner
from rndf.inference.relation import infer_relation
from rndf.io import rng_for
from rndf.sim import Scene
from rndf.tasks.success import CRITERIA


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="mug_on_rack")
    ap.add_argument("--pose", default="upright")
    ap.add_argument("--settings", default="0:0,8:1,8:0.5,8:0.25,4:0.5")
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--ebm", default=None, help="an energy other than the release's eval.ebm")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    settings = [tuple(float(v) for v in s.split(":")) for s in args.settings.split(",")]
    rel = release_on_train(args.task)
    cfg, task, parents, children = rel.cfg, rel.task, rel.parents, rel.children
    parent_ndf, child_ndf, targets, localize = rel.parent_ndf, rel.child_ndf, rel.targets, rel.localize
    base = settings_of("refine", cfg.eval.refine)
    refiner = EnergyRefiner(args.ebm or cfg.eval.ebm, task.name, parent_ndf, child_ndf, base)
    outcomes = {s: [] for s in settings}
    with Scene(to_plain(cfg.scene)) as scene:
        for i in range(args.trials):
            rng = rng_for(args.seed, "refine_sweep", task.name, args.pose, i)
            setup = trial_setup(scene, args.pose, parents, children, rng)
            parent_points, child_points = observe_pair(scene, setup)
            seed = int(rng.integers(1 << 30))
            T_B = infer_relation(parent_ndf, child_ndf, targets, parent_points, child_points, localize, seed).T_B
            row = []
            for steps, gain in settings:
                pose = T_B
                if steps > 0:
                    refiner.settings = replace(base, steps=int(steps), gain_scale=gain)
                    pose = refiner(parent_points, child_points, T_B, seed).T_B
                res = judge_relation(scene, task, setup, pose).to_dict()
                outcomes[steps, gain].append(res)
                row.append(f"{int(steps)}:{gain:g}={'ok' if res['success'] else 'x'}")
            print(f"trial {i}: " + " ".join(row), flush=True)
    print(f"\n{task.name}, {args.pose}, train instances, {args.trials} trials (seed {args.seed})\n")
    print("| steps | gain_scale | success | " + " | ".join(f"{c} fails" for c in CRITERIA) + " |")
    print("|---|---|---|" + "---|" * len(CRITERIA))
    for (steps, gain), rs in outcomes.items():
        fails = [str(sum(not r[c] for r in rs)) for c in CRITERIA]
        print(f"| {int(steps)} | {gain:g} | {np.mean([r['success'] for r in rs]) * 100:.0f} % | "
              + " | ".join(fails) + " |")


if __name__ == "__main__":
    main()
