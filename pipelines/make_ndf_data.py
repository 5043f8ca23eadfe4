"""Stage 3, ndf_data: rendered clouds + SDF-labelled queries for NDF training, in shards."""

from __future__ import annotations

import time

from omegaconf import DictConfig, OmegaConf

from pipelines._run import stage_main


def make_ndf_data(cfg: DictConfig) -> dict:
    from rndf.data.ndf_samples import make_ndf_samples

    rand = OmegaConf.to_container(cfg.ndf_data, resolve=True)
    rand.pop("out_dir")
    return make_ndf_samples(cfg.category.name, cfg.objects_dir, cfg.sdf_dir, cfg.out_dir,
                            OmegaConf.to_container(cfg.scene, resolve=True), rand,
                            OmegaConf.to_container(cfg.profile.ndf_data, resolve=True), cfg.seed,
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
