"""Stage train_ndf: fit one category's NDF (one run, or the release recipe's phases); write
models/ndf_<category>.ckpt and its metrics."""

from __future__ import annotations

from omegaconf import DictConfig

from pipelines._run import stage_main


@stage_main("train_ndf")
def main(cfg: DictConfig) -> None:
    from rndf.errors import RndfError

    if cfg.recipe == "release":
        from rndf.models.phases import train_phases

        metrics = train_phases(cfg)
    elif cfg.recipe == "single":
        from rndf.models.train import train

        metrics = train(cfg)
    else:
        raise RndfError(f"recipe must be single or release, not '{cfg.recipe}'")
    print(f"train_ndf: {cfg.category.name} {metrics['steps']} steps, val loss {metrics['val/loss']:.4f}, "
          f"IoU {metrics['val/iou']:.3f} -> {cfg.release_path}")


if __name__ == "__main__":
    main()
