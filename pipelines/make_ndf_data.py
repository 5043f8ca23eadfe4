"""Stage 3, ndf_data: rendered clouds + SDF-labelled queries for NDF training, in shards."""

from __future__ import annotations

import time

from omegaconf import DictConfig

from pipelines._run import stage_main
from rndf.config_store import to_plain


def make_ndf_data(cfg: DictConfig) -> dict:
    from rndf.data.ndf_samples import make_ndf_samples

    rand = to_plain(cfg.ndf_data)
    rand.pop("out_dir")
    return make_ndf_samples(cfg.category.name, cfg.objects_dir, cfg.sdf_dir, cfg.out_dir,
                            to_plain(cfg.scene), rand,
                            to_plain(cfg.profile.ndf_data), cfg.seed,
                            cfg.n_workers)


@stage_main("make_ndf_data")
def main(cfg: DictConfig) -> None:
    t0 = time.perf_counter()
    manifest = make_ndf_data(cfg)
    n = sum(manifest["counts"].values())
    dt = time.perf_counter() - t0
    print(f"ndf_data: {manifest['category']} {manifest['counts']} samples in {dt:.1f} s "
          f"({dt / max(n, 1):.3f} s/sample) -> {cfg.out_dir}/{manifest['category']}")


if __name__ == "__main__":
    main()
