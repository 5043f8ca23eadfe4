"""How far the relation energy brings a child back from a known error: its basin and its precision.

    python benchmarks/ebm_basin.py --task mug_on_rack --trials 20 --levels 0:0,0.01:5,0.025:10,0.05:15

Each trial poses a random pair as an evaluation trial does (own seed stream, `ebm_basin`), takes
the oracle's T_B (the true poses and semantic frames) and moves the child off it, about its
observed centroid, by each `metres:degrees` level (a random direction and a random axis), then
refines that pose with the task's test-time settings (`eval.refine`, conf/refine/<task>.yaml) and
with the energy as trained (its own dof and step bounds, gain 1). Prints, per level and setting,
the median relation error against the oracle relation (`relation_errors`: the child frame's
distance from the peg or axis, and its tilt) before -> after, and the success check before ->
after. Nothing is chosen from it (the split is a flag; default test: the instances no energy saw).
`--ebm PATH` refines with another energy file (default: the release's, `eval.ebm`); `--setting
NAME:key=value,...` adds a column refined with those `eval.refine` settings over the test-time ones
(e.g. `tr5:max_step_translation=0.005,max_step_rotation=0.02`).
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
import torch
from omegaconf import OmegaConf
from scipy.spatial.transform import Rotation

from _release_on_train import release_on_train
from rndf.config_store import settings_of, to_plain
from rndf.evaluation.relational import judge_relation, observe_pair, relation_errors, trial_setup
from rndf.geometry import make_pose, random_rotation, transform_points
from rndf.inference.refine import EnergyRefiner, RefineSettings
from rndf.io import rng_for
from rndf.sim import Scene
from rndf.tasks.oracle import oracle_relation


def off_by(T_B: np.ndarray, centroid: np.ndarray, metres: float, degrees: float, rng) -> np.ndarray:
    """T_B followed by a turn of `degrees` about a random axis through `centroid` and a shift of `metres`."""
    R = Rotation.from_rotvec(random_rotation(rng)[:, 0] * np.radians(degrees)).as_matrix()
    shift = random_rotation(rng)[:, 0] * metres
    turn = make_pose(R, centroid - R @ centroid + shift)
    return turn @ T_B


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="mug_on_rack")
    ap.add_argument("--pose", default="upright")
    ap.add_argument("--split", default="val")
    ap.add_argument("--levels", default="0:0,0.01:5,0.025:10,0.05:15")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--ebm", default=None, help="an energy file (default: eval.ebm, the release's)")
    ap.add_argument("--setting", action="append", default=[], help="NAME:key=value,... over the test-time settings")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    levels = [tuple(float(v) for v in s.split(":")) for s in args.levels.split(",")]
    rel = release_on_train(args.task, args.split)
    cfg, task, parents, children = rel.cfg, rel.task, rel.parents, rel.children
    tuned = settings_of("refine", cfg.eval.refine)
    trained = replace(tuned, dof=None, max_step_translation=None, max_step_rotation=None, gain_scale=1.0)
    settings = {"test-time (conf/refine)": tuned, "as trained": trained}
    for spec in args.setting:
        name, _, pairs = spec.partition(":")
        if not name or not pairs or any("=" not in kv for kv in pairs.split(",")):
            raise SystemExit(f"--setting {spec!r}: expected NAME:key=value,...")
        over = OmegaConf.to_container(OmegaConf.from_dotlist(pairs.split(",")))   # values typed as in overrides
        unknown = sorted(set(over) - set(RefineSettings.__dataclass_fields__))
        if unknown:
            raise SystemExit(f"--setting: {', '.join(unknown)} not eval.refine settings "
                             f"({', '.join(RefineSettings.__dataclass_fields__)})")
        settings[name] = replace(tuned, **over)
    refiner = EnergyRefiner(args.ebm or cfg.eval.ebm, task.name, rel.parent_ndf, rel.child_ndf, tuned)
    rows = {(lv, name): [] for lv in levels for name in ("start", *settings)}
    scene_cfg = to_plain(cfg.scene)
    with Scene(scene_cfg) as scene, Scene(scene_cfg, table=False) as free:
        for i in range(args.trials):
            rng = rng_for(args.seed, "ebm_basin", task.name, args.pose, i)
            setup = trial_setup(scene, args.pose, parents, children, rng)
            parent_points, child_points = observe_pair(scene, setup)
            relation = oracle_relation(free, setup.parent, setup.child, task.relation, rng)
            T_oracle = setup.parent_pose @ relation @ np.linalg.inv(setup.child_pose)
            seed = int(rng.integers(1 << 30))
            centroid = transform_points(T_oracle, child_points).mean(axis=0)
            for lv in levels:
                start = off_by(T_oracle, centroid, *lv, rng)
                poses = {"start": start}
                for name, s in settings.items():
                    refiner.settings = s
                    poses[name] = refiner(parent_points, child_points, start, seed).T_B
                for name, T in poses.items():
                    rows[lv, name].append({**relation_errors(task, setup, T),
                                           "success": judge_relation(scene, task, setup, T).success})
            print(f"trial {i + 1}/{args.trials} done", flush=True)
    print(f"\n{task.name}, {args.pose}, {args.split} instances, {args.trials} trials (seed {args.seed}); "
          f"relation error median (cm, deg) and success\n")
    print("| off the oracle by | start | " + " | ".join(settings) + " |")
    print("|---|---|" + "---|" * len(settings))
    for lv in levels:
        cells = []
        for name in ("start", *settings):
            rs = rows[lv, name]
            cells.append(f"{np.median([r['relation_err_m'] for r in rs]) * 100:.2f} cm, "
                         f"{np.median([r['relation_err_deg'] for r in rs]):.1f} deg, "
                         f"{np.mean([r['success'] for r in rs]) * 100:.0f} %")
        print(f"| {lv[0] * 100:g} cm, {lv[1]:g} deg | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
