"""Seconds per relational trial and the cost of recording it, side by side in one run.

    python benchmarks/relation_speed.py [--task mug_on_rack] [--model default] [--trials 3]

Uses freshly initialised NDFs of the chosen size (speed does not depend on the weights), targets
built from the task's demos (data/demos/<task>, `dvc repro demos`), and the evaluation harness on
upright test trials, with the evaluation's localisation settings (`eval.localize` in
conf/evaluate.yaml): once without recording, once without recording and with every init run to
the end (no `prune_after`), once recording as `eval.record=true` does (a Rerun trace every 5th
iteration and an MCAP rollout every 10th physics step). Prints seconds per trial, inference
seconds, and the file sizes.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

from _release_on_train import config_on_split
from rndf.demos import read_demos
from rndf.evaluation.relational import run_trials
from rndf.inference.relation import LocalizeSettings, build_targets, infer_relation
from rndf.models import NDF, NDFConfig
from rndf.objects.instance import list_instances
from rndf.recording import RolloutWriter, TrialRecorder, TrialRecording
from rndf.tasks import load_task

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="mug_on_rack")
    ap.add_argument("--model", default="default")
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("/tmp/rndf_relation_speed"))
    ap.add_argument("--release", action="store_true",
                    help="use the committed models/ndf_<category>.ckpt and models/targets_<task>.pt")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    task = load_task(args.task)
    model = NDFConfig.from_dict(OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "model" / f"{args.model}.yaml")))
    # the evaluation's own settings (inits, iterations, points, surface term, pruning)
    settings = LocalizeSettings(**OmegaConf.to_container(config_on_split(task.name, "val")[0].eval.localize))
    if args.release:
        from rndf.inference.relation import Relation

        rel = Relation.load(task.name, ROOT / "models", settings)
        parent, child, targets = rel.parent_ndf, rel.child_ndf, rel.targets
        args.model = "release checkpoints"
    else:
        torch.manual_seed(0)
        parent, child = NDF(model, task.parent).eval(), NDF(model, task.child).eval()
        targets = build_targets(task.name, parent, child, read_demos(ROOT / "data" / "demos" / task.name)[:2],
                                rounds=0, settings=settings)
    scene = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "scene" / "reference.yaml"))
    objects = ROOT / "data" / "objects"
    parents, children = list_instances(objects / task.parent, "val"), list_instances(objects / task.child, "val")

    def predictor(s: LocalizeSettings):
        def predict(p, c, seed, recorder=None):
            return infer_relation(parent, child, targets, p, c, s, seed, recorder).T_B, {}
        predict.accepts_recorder = True
        return predict

    rows = []
    def recording(i):
        return TrialRecording(TrialRecorder(args.out / f"trial_{i}.rrd", every=5),
                              RolloutWriter(args.out / f"trial_{i}.mcap", {"trial": i}, {}, every=10))

    pruned = settings.prune_after is not None
    runs = [("not recorded", settings, None),
            *([("not recorded, every init to the end", replace(settings, prune_after=None, prune_keep=None), None)]
              if pruned else []),
            ("recorded (.rrd + .mcap)", settings, recording)]
    for label, s, factory in runs:
        t0 = time.perf_counter()
        recs = run_trials(task, "upright", predictor(s), parents, children, scene, args.trials, seed=0,
                          recorder_for=factory)
        wall = (time.perf_counter() - t0) / args.trials
        inf = float(np.mean([r["inference_seconds"] for r in recs]))
        sizes = {}
        for r in recs:
            for path in r.get("recordings", []):
                sizes.setdefault(Path(path).suffix, []).append(Path(path).stat().st_size / 2**20)
        rows.append((label, wall, inf, {k: float(np.mean(v)) for k, v in sizes.items()}))
    prune = f", best {settings.prune_keep} on after {settings.prune_after}" if pruned else ""
    print(f"{args.task}, model={args.model}, {settings.n_inits} inits x {settings.n_iters} iterations{prune}, "
          f"{len(targets.query)} queries, {args.trials} upright trials, {args.threads} threads\n")
    print("| | s / trial | inference s / trial | .rrd MiB / trial | .mcap MiB / trial |")
    print("|---|---|---|---|---|")
    for label, wall, inf, size in rows:
        print(f"| {label} | {wall:.2f} | {inf:.2f} | {size.get('.rrd', 0):.2f} | {size.get('.mcap', 0):.2f} |")
    print(f"\nrecording costs {100 * (rows[-1][1] / rows[0][1] - 1):+.1f}% wall time per trial")
    if pruned:
        print(f"pruning: {rows[0][1] / rows[1][1]:.2f}x the wall time per trial of every init to the end")


if __name__ == "__main__":
    main()
