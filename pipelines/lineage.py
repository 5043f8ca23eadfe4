"""Walk from a metrics file (or checkpoint, targets, demo, manifest) back to everything that
produced it, and say whether each file on disk still has the recorded hash.

    python -m pipelines.lineage metrics/matrix/mug_on_rack/upright/rndf/metrics.json
    python -m pipelines.lineage models/ndf_mug.metrics.json models/ndf_mug.eval.json
    python -m pipelines.lineage models/ndf_mug.ckpt --config     # also the embedded config

Exit status 0 when every link matches, 1 when something differs or is missing, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
import sys

import yaml

from rndf.errors import RndfError


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="+")
    ap.add_argument("--config", action="store_true", help="print the config embedded in checkpoints")
    ap.add_argument("--json", action="store_true", help="print the trees as JSON")
    args = ap.parse_args()
    from rndf.lineage import render, walk
    from rndf.models.checkpoint import read_checkpoint

    trees, ok = [], True
    for path in args.paths:
        link = walk(path)
        trees.append(link)
        if link.status == "missing":
            print(f"lineage: error: {path} does not exist", file=sys.stderr)
            sys.exit(2)
        ok &= link.all_match()
    if args.json:
        print(json.dumps([t.to_dict() for t in trees], indent=1, default=str))
    else:
        for t in trees:
            print(render(t))
            problems = t.problems()
            print("-> every link matches" if not problems else
                  "-> " + "; ".join(problems) + " (regenerate with `dvc repro`, or see `dvc status`)")
    if args.config:
        for path in args.paths:
            if path.endswith(".ckpt"):
                try:
                    print(f"config of {path}:\n" + yaml.safe_dump(read_checkpoint(path)["config"], sort_keys=False))
                except RndfError as exc:
                    print(f"lineage: error: {exc}", file=sys.stderr)
                    sys.exit(2)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
