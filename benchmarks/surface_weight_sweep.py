"""Localisation errors against `eval.localize.surface_weight` (or any other localisation
setting), on TRAIN instances only.

    python benchmarks/surface_weight_sweep.py --task mug_on_rack --weights 0,0.1,0.3,1 --trials 6
    python benchmarks/surface_weight_sweep.py --task mug_on_rack --trials 6 \
        --variants "release:;pruned:prune_after=50,prune_keep=5"

`--variants` replaces `--weights`: `name:key=value,...` overrides of `eval.localize` per variant
(`;`-separated; an empty list is the release's settings). The table then also gives the mean
seconds per localisation of each variant (same trials, same seeds, one after the other).

The weight of the query points' distance term (`rndf.inference.objective.SurfaceDistanceMatch`)
is chosen here, never on the test split. Each trial poses a random pair of train instances as
an upright evaluation trial does (own seed stream, `sweep`), observes them, localises the
committed targets' query set on both clouds for every weight (same seeds), and measures the
evaluation's diagnostics (`rndf.evaluation.relational.frame_errors`): the parent's query origin
from the peg's / rim's axis, the child's from its relation frame. Prints a markdown table:
median error and the share of gross misses (> 3 cm) per role and weight.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import fields, replace

import numpy as np
import torch

from _release_on_train import release_on_train
from rndf.config_store import to_plain
from rndf.evaluation.records import QueryFrames
from rndf.evaluation.relational import frame_errors, observe_pair, trial_setup
from rndf.inference.relation import localize
from rndf.io import rng_for
from rndf.sim import Scene


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="mug_on_rack")
    ap.add_argument("--weights", default="0,0.1,0.3,1")
    ap.add_argument("--trials", type=int, default=6)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--variants", default=None, help='"name:key=value,...;name2:..." (replaces --weights)')
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    rel = release_on_train(args.task)
    cfg, task, parents, children, targets, base = rel.cfg, rel.task, rel.parents, rel.children, rel.targets, rel.localize
    variants = (_parse_variants(args.variants, base) if args.variants else
                {f"{float(w):g}": replace(base, surface_weight=float(w)) for w in args.weights.split(",")})
    weights = list(variants)
    ndfs = {"parent": rel.parent_ndf, "child": rel.child_ndf}
    errors = {(role, w): [] for role in ndfs for w in weights}
    seconds = {w: [] for w in weights}
    with Scene(to_plain(cfg.scene)) as scene:
        for i in range(args.trials):
            rng = rng_for(args.seed, "sweep", task.name, "upright", i)
            setup = trial_setup(scene, "upright", parents, children, rng)
            clouds = dict(zip(("parent", "child"), observe_pair(scene, setup)))
            seed = int(rng.integers(1 << 30))
            for w in weights:
                s = variants[w]
                for j, role in enumerate(ndfs):
                    t0 = time.perf_counter()
                    res = localize(ndfs[role], clouds[role], targets.query, getattr(targets, f"target_{role}"),
                                   s, seed=2 * seed + j, distance=getattr(targets, f"distance_{role}"))
                    seconds[w].append(time.perf_counter() - t0)
                    err = frame_errors(task, setup, QueryFrames(localised={role: np.asarray(res.pose).tolist()}))
                    errors[role, w].append(err[f"{role}_frame_err_m"])
            print(f"trial {i}: " + "  ".join(f"{w} " + "/".join(f"{errors[r, w][-1] * 100:.1f}" for r in ndfs)
                                             for w in weights) + " cm (parent/child)", flush=True)
    print(f"\n{task.name}, train instances, {args.trials} upright trials, {base.n_inits} inits x "
          f"{base.n_iters} iterations\n")
    print(f"| {'variant' if args.variants else 'surface_weight'} | parent median | parent > 3 cm | child median | "
          "child > 3 cm | s / localisation |")
    print("|---|---|---|---|---|---|")
    for w in weights:
        cells = []
        for role in ndfs:
            e = np.asarray(errors[role, w])
            cells += [f"{np.median(e) * 100:.2f} cm", f"{int((e > 0.03).sum())}/{len(e)}"]
        print(f"| {w} | " + " | ".join(cells) + f" | {np.mean(seconds[w]):.2f} |")


def _parse_variants(text: str, base):
    """'name:key=value,...;...' -> {name: LocalizeSettings}; values parsed as numbers, none/null."""
    known = {f.name for f in fields(base)}
    out = {}
    for item in filter(None, (v.strip() for v in text.split(";"))):
        name, _, body = item.partition(":")
        changes = {}
        for kv in filter(None, body.split(",")):
            key, _, value = kv.partition("=")
            if key not in known:
                raise SystemExit(f"unknown localisation setting '{key}' (known: {', '.join(sorted(known))})")
            changes[key] = None if value.lower() in ("none", "null") else (int(value) if value.isdigit() else float(value))
        out[name] = replace(base, **changes)
    return out


if __name__ == "__main__":
    main()
