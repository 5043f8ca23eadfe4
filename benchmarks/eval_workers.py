"""Wall time of one evaluation setting judged by N worker processes against one process, side by side.

    python benchmarks/eval_workers.py --task bowl_on_mug --pose upright --method rndf --trials 100 \
        --threads 2 --workers 2 --out-dir metrics/matrix/bowl_on_mug/upright/rndf \
        --metrics metrics/speed/eval_workers.json

Runs `pipelines.evaluate` twice in child processes, one after the other on the same trials: first
`eval.workers=1 eval.threads=T` (into `--one-dir`), then `eval.workers=N eval.threads=T` (into
`--out-dir`: the run is a normal evaluation and can be a matrix cell). Both start afresh
(`eval.resume=false`). It prints and writes the wall seconds of each, their ratio, the trials
whose outcome differs (none: the workers split the trials, not the work of a trial) and the
largest difference between the two runs' predicted poses (float rounding: one process runs T
torch threads, each worker T / N, and a thread count changes the order of a sum).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from rndf.evaluation.records import TrialRecord
from rndf.evaluation.trial_log import read_records

ROOT = Path(__file__).resolve().parents[1]


def _run(args: argparse.Namespace, workers: int, out: Path) -> float:
    cmd = [sys.executable, "-m", "pipelines.evaluate", f"task={args.task}", f"method={args.method}",
           f"eval.pose={args.pose}", f"eval.n_trials={args.trials}", f"eval.threads={args.threads}",
           f"eval.workers={workers}", f"eval.out_dir={out}", "eval.resume=false",
           f"hydra.run.dir=outputs/hydra/eval_workers/{workers}"]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _records(out: Path) -> dict[int, TrialRecord]:
    return {r.trial: r for r in read_records(out / "trials.jsonl")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", default="bowl_on_mug")
    ap.add_argument("--pose", default="upright")
    ap.add_argument("--method", default="rndf")
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out-dir", type=Path, required=True, help="where the eval.workers=N run is written")
    ap.add_argument("--one-dir", type=Path, default=Path("outputs/eval_workers/one_process"),
                    help="where the one-process run is written")
    ap.add_argument("--metrics", type=Path, help="write the figures here (JSON)")
    args = ap.parse_args()
    one = _run(args, 1, args.one_dir)
    many = _run(args, args.workers, args.out_dir)
    a, b = _records(args.one_dir), _records(args.out_dir)
    differ = sorted(t for t in set(a) | set(b) if t not in a or t not in b or a[t].success != b[t].success)
    pose_diff = max((float(np.abs(np.subtract(a[t].T_B, b[t].T_B)).max()) for t in set(a) & set(b)
                     if a[t].T_B is not None and b[t].T_B is not None), default=0.0)
    result = {"command": "python " + " ".join(shlex.quote(x) for x in sys.argv),
              "task": args.task, "pose": args.pose, "method": args.method, "trials": args.trials,
              "threads": args.threads, "workers": args.workers, "cpus": os.cpu_count(),
              "machine": platform.processor() or platform.machine(),
              "wall_seconds": {"1 worker": round(one, 1), f"{args.workers} workers": round(many, 1)},
              "speedup": round(one / many, 2), "trials_whose_outcome_differs": differ,
              "max_pose_difference": pose_diff}
    print(f"{args.task} {args.pose} {args.method}, {args.trials} trials, {args.threads} threads: "
          f"1 worker {one:.0f} s, {args.workers} workers {many:.0f} s ({one / many:.2f}x); "
          f"trials whose outcome differs: {differ or 'none'}; largest pose difference {pose_diff:.1e}")
    if args.metrics:
        args.metrics.parent.mkdir(parents=True, exist_ok=True)
        args.metrics.write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
