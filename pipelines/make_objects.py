"""Stage 1, objects: procedural instances (or imported user meshes) for one category."""

from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from pipelines._run import stage_main
from rndf.config_store import to_plain


def make_objects(cfg: DictConfig) -> dict:
    from rndf.objects.dataset import make_procedural
    from rndf.objects.splits import split_counts

    prof = cfg.profile.objects
    counts = split_counts(cfg.n, prof.n_train, prof.n_val, prof.n_test, cfg.objects.val_fraction,
                          cfg.objects.test_fraction)
    if cfg.source_dir is not None:
        from rndf.objects.importer import import_directory

        return import_directory(cfg.category.name, cfg.source_dir, cfg.out_dir, up_axis=cfg.up_axis,
                                mesh_scale=cfg.mesh_scale, height_range=cfg.category.import_height,
                                val_fraction=cfg.objects.val_fraction,
                                test_fraction=cfg.objects.test_fraction, seed=cfg.seed,
                                max_instances=cfg.n, coacd_cfg=cfg.objects["import"].coacd,
                                shell=cfg.objects["import"].shell)
    return make_procedural(cfg.category.name, cfg.category.generator, cfg.out_dir, counts,
                           cfg.seed, prof.visual_segments, prof.collision_segments,
                           to_plain(cfg.objects.corruption),
                           OmegaConf.to_container(cfg.category.widened), list(cfg.objects.widened_splits))


@stage_main("make_objects")
def main(cfg: DictConfig) -> None:
    manifest = make_objects(cfg)
    print(f"objects: {manifest['category']} {manifest['counts']} -> {cfg.out_dir}/{manifest['category']}")


if __name__ == "__main__":
    main()
