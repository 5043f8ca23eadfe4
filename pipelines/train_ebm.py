"""Stage: train a task's relation energy (EBM refinement, spec A3) from its demos and NDFs."""

from __future__ import annotations

from omegaconf import DictConfig

from pipelines._run import stage_main


@stage_main("train_ebm")
def main(cfg: DictConfig) -> None:
    from rndf.models.ebm_train import train_ebm

    m = train_ebm(cfg)
    print(f"train_ebm: {cfg.task.name}: {m['steps']} steps in {m['train_minutes']:.1f} min, held-out Chamfer "
          f"{100 * m['val/start_chamfer']:.2f} -> {100 * m['val/final_chamfer']:.2f} cm -> {cfg.out_path}")


if __name__ == "__main__":
    main()
