"""Judge an evaluation's recorded predictions again, from its trials.jsonl: a check that the trials
reproduce, and the unrefined outcome's `fell_away` / `penetration_m` for runs recorded before
trials kept them (so their `spec_success_rate`, the paper's criteria, can be given).

    python benchmarks/rejudge.py metrics/evaluate/mug_on_rack/rndf_ebm_upright [DIR ...] [--seed 123]

Each trial's pair and poses are rebuilt from (seed, task, pose mode, index) as `pipelines.evaluate`
builds them (the recorded instance names and poses must agree), and its recorded T_B (and
`T_B_before_refinement`) judged by the evaluation's check. Prints, per run: how many trials
reproduced every criterion, and the success rates by this check and by the spec's criteria, for
the prediction and for the unrefined one. `--out F.json` keeps the per-trial outcomes. Nothing in
the run directory is changed. A diagnosis, not a stage.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from _release_on_train import config_on_split
from pipelines.evaluate import _instances
from rndf.evaluation.failures import read_trials, task_of
from rndf.evaluation.relational import judge_relation, setup_matches, spec_success_rate, trial_setup
from rndf.io import rng_for, write_json
from rndf.sim import Scene
from rndf.tasks.success import CRITERIA

KEYS = ("success", *CRITERIA, "fell_away", "penetration_m")


def rejudge(run_dir: Path, seed: int, split: str) -> dict:
    metrics = json.loads((run_dir / "metrics.json").read_text())
    cfg, task = config_on_split(task_of(run_dir), split)
    mode = metrics["pose"]
    parents, children = _instances(cfg, "parent"), _instances(cfg, "child")
    out, agree = [], 0
    with Scene(OmegaConf.to_container(cfg.scene, resolve=True)) as scene:
        for r in read_trials(run_dir):
            if "T_B" not in r:
                out.append({"trial": r["trial"], "error": r.get("error")})
                continue
            setup = trial_setup(scene, mode, parents, children, rng_for(seed, "evaluate", task.name, mode, r["trial"]))
            if not setup_matches(setup, r):
                raise SystemExit(f"rejudge: {run_dir} trial {r['trial']}: not the pair or poses that seed {seed} "
                                 f"and split {split} give; pass the run's --seed / --split")
            now = judge_relation(scene, task, setup, r["T_B"]).to_dict()
            row = {"trial": r["trial"], **{k: now[k] for k in KEYS}}
            agree += all(bool(now[c]) == bool(r[c]) for c in ("success", *CRITERIA))
            if "T_B_before_refinement" in r.get("info", {}):
                then = judge_relation(scene, task, setup, r["info"]["T_B_before_refinement"]).to_dict()
                row["before_refinement"] = {k: then[k] for k in KEYS}
                agree_b = all(bool(then[c]) == bool(r["before_refinement"][c]) for c in ("success", *CRITERIA))
                row["before_refinement"]["reproduced"] = bool(agree_b)
            out.append(row)
    judged = [o for o in out if "success" in o or "error" in o]
    summary = {"run": str(run_dir), "task": task.name, "pose": mode, "n_trials": len(out),
               "reproduced": int(agree), "success_rate": float(np.mean([bool(o.get("success")) for o in judged])),
               "spec_success_rate": spec_success_rate([{"fell_away": False, **o} for o in judged])}
    before = [o["before_refinement"] for o in out if "before_refinement" in o]
    if before:
        summary["before_refinement"] = {
            "n_trials": len(before), "reproduced": int(sum(b["reproduced"] for b in before)),
            "success_rate": float(np.mean([b["success"] for b in before])),
            "spec_success_rate": spec_success_rate(before)}
    return {"summary": summary, "trials": out}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--seed", type=int, default=123, help="the run's eval.seed")
    ap.add_argument("--split", default="test", help="the run's eval.split")
    ap.add_argument("--out", type=Path, default=None, help="write every run's per-trial outcomes here (JSON)")
    args = ap.parse_args()
    results = [rejudge(d, args.seed, args.split) for d in args.runs]
    for res in results:
        print(json.dumps(res["summary"]))
    if args.out:
        write_json(args.out, results)


if __name__ == "__main__":
    main()
