"""Seconds of the clearance step with and without its witness points, side by side on real trials.

    python benchmarks/clearance_speed.py --task bottle_in_container --pose upright \
        --source metrics/matrix/bottle_in_container/upright/rndf --trials 10

Runs the evaluation twice on the same trials, reusing the R-NDF localisations of a finished run
(`eval.predictions_from=SOURCE`, so nothing is localised again and only the placement steps run):
once with `eval.clearance.witnesses=0` (every tested point of every direction at every push
length, the step as first written) and once with the default witnesses. Checks that both give the
same relative pose on every trial (the witnesses only reject a direction early, never accept one)
and prints the clearance step's seconds per trial of each and their ratio.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

from rndf.evaluation.records import TrialRecord
from rndf.evaluation.trial_log import read_records

ROOT = Path(__file__).resolve().parents[1]


def run(args, witnesses: int, out: Path) -> list[dict]:
    cmd = [sys.executable, "-m", "pipelines.evaluate", f"task={args.task}", f"eval.pose={args.pose}",
           "eval.method=rndf", f"eval.n_trials={args.trials}", f"eval.seed={args.seed}",
           f"eval.predictions_from={args.source}", f"eval.out_dir={out}", "eval.threads=1", "eval.resume=false",
           f"eval.clearance.witnesses={witnesses}", f"hydra.run.dir={out}/hydra"]
    subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    return read_records(out / "trials.jsonl")


def clearance_seconds(records: list[TrialRecord]) -> np.ndarray:
    return np.array([r.steps.clearance["seconds"] for r in records if r.steps.clearance is not None])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--task", default="bottle_in_container")
    ap.add_argument("--pose", default="upright")
    ap.add_argument("--source", type=Path, default=Path("metrics/matrix/bottle_in_container/upright/rndf"))
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--seed", type=int, default=123)
    ap.add_argument("--witnesses", type=int, default=8)
    ap.add_argument("--out", type=Path, default=Path("/tmp/rndf_clearance_speed"))
    args = ap.parse_args()
    full = run(args, 0, args.out / "all_points")
    fast = run(args, args.witnesses, args.out / f"witnesses_{args.witnesses}")
    same = [np.array_equal(a["T_B"], b["T_B"]) and a["success"] == b["success"]
            for a, b in zip(full, fast) if "T_B" in a and "T_B" in b]
    t_full, t_fast = clearance_seconds(full), clearance_seconds(fast)
    print(f"{args.task} {args.pose}, {len(full)} trials from {args.source}")
    print("| clearance step | s / trial (mean) | max |")
    print("|---|---|---|")
    print(f"| every point (witnesses 0) | {t_full.mean():.2f} | {t_full.max():.2f} |")
    print(f"| witnesses {args.witnesses} | {t_fast.mean():.2f} | {t_fast.max():.2f} |")
    print(f"ratio {t_fast.sum() / t_full.sum():.3f}; identical T_B and outcome on {sum(same)} of {len(full)} trials")
    if not all(same) or len(same) != len(full):
        raise SystemExit("clearance_speed: the witnesses changed a placement")


if __name__ == "__main__":
    main()
