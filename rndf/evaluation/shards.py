"""Merge the shards of one evaluation (runs of `eval.trials=START:END`) into the whole run.

    python -m pipelines.evaluate ... eval.trials=0:50 eval.out_dir=A      # e.g. on two machines
    python -m pipelines.evaluate ... eval.trials=50:100 eval.out_dir=B
    python -m rndf.evaluation.shards A B --out DIR

The shards must be one setting (the same resume key: config and input files) and together hold
every trial of eval.n_trials once; DIR then holds what one process writes for the same setting.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rndf.errors import RndfError


def merge_shards(shards: list[str | Path], out: str | Path) -> dict:
    """Write the merged run into `out`; its metrics (with the table)."""
    from rndf.evaluation.runner import write_run
    from rndf.evaluation.trial_log import read_records
    from rndf.io import ensure_dir
    from rndf.provenance import RUN_PROVENANCE

    if not shards:
        raise RndfError("shards: name at least one shard directory")
    metas, provs, records = [], [], {}
    for d in map(Path, shards):
        if not all((d / f).is_file() for f in ("metrics.json", "trials.jsonl", RUN_PROVENANCE)):
            raise RndfError(f"shards: {d} is not a finished evaluation run (metrics.json, trials.jsonl, provenance.json)")
        metas.append(json.loads((d / "metrics.json").read_text()))
        provs.append(json.loads((d / RUN_PROVENANCE).read_text()))
        for r in read_records(d / "trials.jsonl"):
            if r.trial in records:
                raise RndfError(f"shards: trial {r.trial} is in two shards (the second: {d})")
            records[r.trial] = r
    if len({p["resume_key"] for p in provs}) > 1:
        raise RndfError("shards: the shards are runs of different settings (their resume keys differ)")
    n = provs[0].get("n_trials_of_run", len(records))
    missing = sorted(set(range(n)) - set(records))
    if missing or len(records) != n:
        raise RndfError(f"shards: trials {missing[:10]}{'...' if len(missing) > 10 else ''} of the run's {n} are in no shard")
    prov = {k: v for k, v in provs[0].items() if k not in ("trials", "n_trials_of_run")}
    m = metas[0]
    return write_run(ensure_dir(out), [records[i] for i in range(n)], m["task"], m["pose"], m["method"], m["seed"],
                     m["split"], sum(x.get("resumed_trials", 0) for x in metas), prov)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("shards", nargs="+", help="the shards' eval.out_dir directories")
    ap.add_argument("--out", required=True, help="the merged run's directory")
    args = ap.parse_args(argv)
    try:
        metrics = merge_shards(args.shards, args.out)
    except RndfError as exc:
        print(f"shards: error: {exc}", file=sys.stderr)
        sys.exit(2)
    print(metrics.pop("table"))


if __name__ == "__main__":
    main()
