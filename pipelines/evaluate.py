"""Stage: evaluate a method on a relational task over trials in PyBullet; metrics and records.

    python -m pipelines.evaluate task=mug_on_rack method=rndf eval.pose=upright eval.n_trials=20

The run itself is `rndf.evaluation.runner.evaluate` (conf/evaluate.yaml; the method presets in
conf/method/).
"""

from __future__ import annotations

import time

from omegaconf import DictConfig

from pipelines._run import stage_main
from rndf.evaluation.runner import evaluate

__all__ = ["evaluate", "main"]


@stage_main("evaluate")
def main(cfg: DictConfig) -> None:
    t0 = time.perf_counter()
    metrics = evaluate(cfg)
    print(metrics.pop("table"))
    print(f"evaluate: {metrics['n_trials']} trials in {time.perf_counter() - t0:.1f} s -> "
          f"{cfg.eval.out_dir}/metrics.json")


if __name__ == "__main__":
    main()
