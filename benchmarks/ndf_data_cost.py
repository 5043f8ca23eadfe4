"""Cost of NDF training samples: seconds and bytes per sample, per profile, in one run.

    python benchmarks/ndf_data_cost.py [--category mug] [--n 40] [--profiles quick default paper]

Generates objects and SDF samples at the quick profile into a temporary directory, then times
`make_ndf_samples` (one worker) for each profile's sample sizes and reports the stored bytes.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from rndf.config_store import to_plain
from rndf.data.ndf_samples import make_ndf_samples
from rndf.data.sdf_samples import make_sdf_samples
from rndf.objects.dataset import make_procedural

CONF = Path(__file__).resolve().parents[1] / "conf"


def cfg_for(profile: str):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="config", overrides=[f"profile={profile}"])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--category", default="mug")
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--profiles", nargs="+", default=["quick", "default", "paper"])
    args = ap.parse_args()
    base = cfg_for("quick")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        make_procedural(args.category, OmegaConf.load(CONF / "category" / f"{args.category}.yaml").generator,
                        tmp / "objects", {"train": 8, "val": 2}, seed=0)
        make_sdf_samples(args.category, tmp / "objects", tmp / "sdf", 20000, 0.5, (0.005, 0.02), 0)
        print(f"category {args.category}, {args.n} train samples per profile, 1 worker\n")
        print("| profile | image | points | queries | s / sample | bytes / sample |")
        print("|---|---|---|---|---|---|")
        for prof in args.profiles:
            cfg = cfg_for(prof)
            sizes = to_plain(cfg.profile.ndf_data)
            sizes.update(n_samples=args.n, n_val_samples=0, shard_size=args.n)
            rand = to_plain(base.ndf_data)
            rand.pop("out_dir")
            out = tmp / f"ndf_{prof}"
            t0 = time.perf_counter()
            make_ndf_samples(args.category, tmp / "objects", tmp / "sdf", out,
                             to_plain(base.scene), rand, sizes, 0)
            dt = time.perf_counter() - t0
            nbytes = sum(p.stat().st_size for p in (out / args.category).glob("train_*.npz"))
            print(f"| {prof} | {sizes['image_width']}x{sizes['image_height']} | {sizes['n_points']} | "
                  f"{sizes['n_query']} | {dt / args.n:.3f} | {nbytes / args.n:,.0f} |")


if __name__ == "__main__":
    main()
