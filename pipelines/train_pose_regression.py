"""Stage: train a task's Pose Regression baseline (R-NDF supp. A5.3) from its demos and NDF encoders."""

from __future__ import annotations

from omegaconf import DictConfig

from pipelines._run import stage_main


@stage_main("train_pose_regression")
def main(cfg: DictConfig) -> None:
    from rndf.baselines.pose_regression_train import train_pose_regression

    m = train_pose_regression(cfg)
    print(f"train_pose_regression: {cfg.task.name}: {m['steps']} steps in {m['train_minutes']:.1f} min, "
          f"held-out Chamfer {100 * m['val/chamfer']:.2f} cm -> {cfg.out_path}")


if __name__ == "__main__":
    main()
