"""Print what a release checkpoint embeds: category, data manifest hash, git revision, config.

    python -m pipelines.lineage models/ndf_mug.ckpt [--config]
"""

from __future__ import annotations

import argparse
import sys

import yaml

from rndf.errors import RndfError


def describe(path: str, show_config: bool = False) -> str:
    from rndf.io import sha256_file
    from rndf.models.checkpoint import read_checkpoint

    ck = read_checkpoint(path)
    prov = ck.get("provenance", {})
    lines = [f"checkpoint: {path}", f"  sha256: {sha256_file(path)}", f"  format: {ck['format']}",
             f"  category: {ck['category']}",
             f"  data manifest sha256: {ck['data_manifest_sha256']}",
             f"  git revision: {prov.get('git_rev', 'unknown')}"
             + (" (with uncommitted changes)" if prov.get("git_dirty") else ""),
             f"  model: {ck['model_config']}",
             f"  metrics: {ck.get('metrics', {})}"]
    if show_config:
        lines += ["  config:", yaml.safe_dump(ck["config"], sort_keys=False).replace("\n", "\n    ")]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--config", action="store_true", help="also print the embedded config")
    args = ap.parse_args()
    try:
        print(describe(args.checkpoint, args.config))
    except RndfError as exc:
        print(f"lineage: error: {exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
