"""Seconds per stage of an R-NDF trial, side by side for several settings on the same trials.

    python benchmarks/relation_speed.py --tasks mug_on_rack bowl_on_mug bottle_in_container \
        --trials 20 --split test --threads 2 \
        --setting defaults: --setting fast:eval.localize.n_query=128,eval.localize.n_iters=60

Each `--setting NAME:key=value,...` is a list of `pipelines.evaluate` overrides (Hydra syntax; an
empty list is the config's defaults). Every setting runs the same trials (same seed, split and
pose) through `rndf.evaluation.runner.evaluate` in this process, one after another, so the seconds are
comparable within one run and never across runs or machines. Per task it prints the median seconds
of each stage (each localisation, the registration, the refinement, the clearance step, the
physics check, the whole inference, the whole trial), each setting's ratio to the first, and the
success of each setting with the trials whose outcome differs from the first's. The records are
kept under `--out/<task>/<setting>/`. Choices are made on `--split val` (the default); `--split
test` is for reporting a choice once.
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import shlex
import sys
import time
from pathlib import Path

import numpy as np

from hydra import compose, initialize_config_dir

from rndf.evaluation.records import TrialRecord
from rndf.evaluation.trial_log import read_records

ROOT = Path(__file__).resolve().parents[1]
STAGES = (("parent localisation", lambda r: (r.steps.localisation or {}).get("parent_seconds")),
          ("child localisation", lambda r: (r.steps.localisation or {}).get("child_seconds")),
          ("registration", lambda r: (r.steps.registration or {}).get("seconds")),
          ("refinement", lambda r: (r.steps.refinement or {}).get("seconds")),
          ("clearance", lambda r: (r.steps.clearance or {}).get("seconds")),
          ("physics check", lambda r: r.judge_seconds),
          ("inference (all of the above but physics)", lambda r: r.inference_seconds),
          ("trial", lambda r: r.seconds))


def parse_setting(spec: str) -> tuple[str, list[str]]:
    name, sep, rest = spec.partition(":")
    if not sep or not name:
        raise SystemExit(f"relation_speed: --setting {spec!r}: expected NAME:key=value,... (NAME: for the defaults)")
    # commas inside brackets belong to a list value (eval.localize.prune_after=[10,30])
    overrides = [kv for kv in re.split(r",(?![^\[]*\])", rest) if kv]
    bad = [kv for kv in overrides if "=" not in kv]
    if bad:
        raise SystemExit(f"relation_speed: --setting {name}: {', '.join(bad)} is not key=value")
    return name, overrides


def run(task: str, name: str, overrides: list[str], args) -> list[dict]:
    from rndf.evaluation.runner import evaluate

    out = args.out / task / name
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        cfg = compose("evaluate", overrides=[f"task={task}", "eval.method=rndf", f"eval.pose={args.pose}",
                                             f"eval.split={args.split}", f"eval.n_trials={args.trials}",
                                             f"eval.seed={args.seed}", f"eval.threads={args.threads}",
                                             f"eval.out_dir={out}", "eval.resume=false", *overrides])
    t0 = time.perf_counter()
    evaluate(cfg)
    wall = time.perf_counter() - t0
    records = read_records(out / "trials.jsonl")
    print(f"{task} / {name}: {len(records)} trials in {wall:.0f} s", flush=True)
    return records


def median(records: list[TrialRecord], get) -> float | None:
    v = [x for r in records if r.T_B is not None and (x := get(r)) is not None]
    return float(np.median(v)) if v else None


def table(task: str, runs: dict[str, list[dict]]) -> str:
    names = list(runs)
    first = names[0]
    head = "| stage (median s) | " + " | ".join(names) + " | " + " | ".join(f"{n} / {first}" for n in names[1:]) + " |"
    rows = [f"### {task}", "", head, "|---" * (1 + 2 * len(names) - 1) + "|"]
    for label, get in STAGES:
        vals = [median(runs[n], get) for n in names]
        if all(v is None for v in vals):
            continue
        fmt = ["-" if v is None else f"{v:.3f}" for v in vals]
        ratio = ["-" if v is None or not vals[0] else f"{v / vals[0]:.2f}x" for v in vals[1:]]
        rows.append(f"| {label} | " + " | ".join(fmt) + " | " + " | ".join(ratio) + " |")
    base = {r.trial: r.success for r in runs[first]}
    rows.append("")
    for n in names:
        ok = [r.success for r in runs[n]]
        differ = sorted(r.trial for r in runs[n] if r.success != base.get(r.trial))
        rows.append(f"- {n}: success {100 * np.mean(ok):.0f} % ({sum(ok)} / {len(ok)})"
                    + ("" if n == first else f"; trials whose outcome differs from {first}: {differ or 'none'}"))
    return "\n".join(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", nargs="+", default=["mug_on_rack", "bowl_on_mug", "bottle_in_container"])
    ap.add_argument("--pose", default="upright")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--split", default="val", help="val to choose; test to report a choice once")
    ap.add_argument("--seed", type=int, default=123)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--setting", action="append", default=None,
                    help="NAME:key=value,... (repeatable; the first is the baseline); default: the defaults")
    ap.add_argument("--out", type=Path, default=Path("outputs/relation_speed"))
    ap.add_argument("--metrics", type=Path, default=None,
                    help="also write the medians, successes and per-trial outcomes to this JSON file")
    args = ap.parse_args()
    settings = [parse_setting(s) for s in (args.setting or ["defaults:"])]
    print(f"{args.trials} {args.pose} trials on the {args.split} split, seed {args.seed}, {args.threads} threads\n")
    summary = {"command": "python benchmarks/relation_speed.py " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
               "machine": f"{platform.machine()} {platform.processor() or ''}".strip(), "cpus": os.cpu_count(),
               "pose": args.pose, "split": args.split, "seed": args.seed, "threads": args.threads,
               "trials": args.trials, "settings": dict(settings), "tasks": {}}
    for task in args.tasks:
        runs = {name: run(task, name, overrides, args) for name, overrides in settings}
        print("\n" + table(task, runs) + "\n", flush=True)
        summary["tasks"][task] = {name: summarise(records) for name, records in runs.items()}
        if args.metrics is not None:
            from rndf.io import write_json

            args.metrics.parent.mkdir(parents=True, exist_ok=True)
            write_json(args.metrics, summary)


def summarise(records: list[TrialRecord]) -> dict:
    """One setting's medians per stage (seconds), success rate and outcome per trial."""
    return {"median_seconds": {label: median(records, get) for label, get in STAGES},
            "success_rate": float(np.mean([r.success for r in records])),
            "success_by_trial": {str(r.trial): r.success for r in records}}


if __name__ == "__main__":
    main()
