"""Stage: the results report (docs/results.md) generated from the committed metrics."""

from __future__ import annotations

from omegaconf import DictConfig

from pipelines._run import stage_main


@stage_main("report")
def main(cfg: DictConfig) -> None:
    from pathlib import Path

    from rndf.evaluation.report import results_markdown
    from rndf.io import write_text

    out = Path(cfg.out_dir) / "results.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text(out, results_markdown(Path(cfg.metrics_dir)))
    print(f"report: {out}")


if __name__ == "__main__":
    main()
