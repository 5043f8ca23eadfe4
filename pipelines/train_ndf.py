"""Stage train_ndf: fit one category's NDF in one resumable run (conf/ndf/<category>.yaml); write
models/ndf_<category>.ckpt and its metrics."""

from __future__ import annotations

from omegaconf import DictConfig

from pipelines._run import stage_main


@stage_main("train_ndf")
def main(cfg: DictConfig) -> None:
    from rndf.models.train import train

    metrics = train(cfg)
    print(f"train_ndf: {cfg.category.name} {metrics['steps']} steps, val loss {metrics['val/loss']:.4f}, "
          f"IoU {metrics['val/iou']:.3f} -> {cfg.release_path}")


if __name__ == "__main__":
    main()
