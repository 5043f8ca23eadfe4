"""Summarise finished `benchmarks/relation_speed.py` runs into one committed JSON file.

    python benchmarks/summarise_speed_runs.py outputs/relation_speed/s3_upright outputs/relation_speed/s3_arbitrary \
        --settings "F1:eval.localize.n_iters=20,..." --out metrics/speed/val_sweep.json

Each directory holds <task>/<setting>/trials.jsonl (relation_speed's --out for one pose); the
pose and split are read from the records' metrics.json. `--settings NAME:overrides` records what
each setting was (the same NAME:key=value,... syntax as relation_speed's --setting).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from relation_speed import parse_setting, summarise  # noqa: E402

from rndf.evaluation.trial_log import read_records  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--settings", action="append", default=[])
    ap.add_argument("--note", default="", help="what the runs were (machine load, threads)")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    out = {"note": args.note, "settings": dict(parse_setting(s) for s in args.settings), "runs": []}
    for d in args.dirs:
        for trials in sorted(d.glob("*/*/trials.jsonl")):
            m = json.loads((trials.parent / "metrics.json").read_text())
            records = read_records(trials)
            out["runs"].append({"task": trials.parent.parent.name, "setting": trials.parent.name,
                                "pose": m["pose"], "split": m["split"], "seed": m["seed"],
                                "n_trials": len(records), **summarise(records)})
    from rndf.io import write_json

    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.out, out)
    print(f"summarise_speed_runs: {len(out['runs'])} runs -> {args.out}")


if __name__ == "__main__":
    main()
