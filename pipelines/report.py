"""Stage: the results report (docs/results.md and its plots under docs/img/) generated from the
committed metrics."""

from __future__ import annotations

from omegaconf import DictConfig

from pipelines._run import stage_main


@stage_main("report")
def main(cfg: DictConfig) -> None:
    from pathlib import Path

    from rndf.evaluation.report import results_markdown
    from rndf.evaluation.report_plots import write_plots
    from rndf.io import write_text

    out = Path(cfg.out_dir) / "results.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text(out, results_markdown(Path(cfg.metrics_dir), Path(cfg.models_dir)))
    plots = write_plots(Path(cfg.metrics_dir), out.parent / "img")
    print(f"report: {out}, {len(plots)} plots in {out.parent / 'img'}")


if __name__ == "__main__":
    main()
