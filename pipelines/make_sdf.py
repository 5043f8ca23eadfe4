"""Stage 2, sdf: signed-distance samples for every instance of one category."""

from __future__ import annotations

from omegaconf import DictConfig

from pipelines._run import stage_main


def make_sdf(cfg: DictConfig) -> dict:
    from rndf.data.sdf_samples import make_sdf_samples

    prof = cfg.profile.sdf
    return make_sdf_samples(cfg.category.name, cfg.objects_dir, cfg.out_dir, prof.n_points,
                            prof.near_fraction, list(cfg.sdf.near_sigmas), cfg.seed)


@stage_main("make_sdf")
def main(cfg: DictConfig) -> None:
    manifest = make_sdf(cfg)
    print(f"sdf: {manifest['category']} {manifest['n_instances']} shapes x {manifest['n_points']} "
          f"points -> {cfg.out_dir}/{manifest['category']}")


if __name__ == "__main__":
    main()
