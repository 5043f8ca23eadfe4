"""Stage: the results report (docs/results.md and its plots under docs/img/) generated from the
committed metrics, and the configuration reference (docs/configuration.md) generated from conf/."""

from __future__ import annotations

from omegaconf import DictConfig

from pipelines._run import stage_main


@stage_main("report")
def main(cfg: DictConfig) -> None:
    from pathlib import Path

    from rndf.config_reference import configuration_markdown
    from rndf.evaluation.report import results_markdown
    from rndf.evaluation.report_plots import dvc_plot_tables, write_plots
    from rndf.io import write_text

    out = Path(cfg.out_dir) / "results.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text(out, results_markdown(Path(cfg.metrics_dir), Path(cfg.models_dir)))
    plots = write_plots(Path(cfg.metrics_dir), out.parent / "img")
    write_text(out.parent / "configuration.md", configuration_markdown(Path(cfg.conf_dir)))
    plots_dir = Path(cfg.plots_dir)
    plots_dir.mkdir(parents=True, exist_ok=True)
    for name, text in dvc_plot_tables(Path(cfg.metrics_dir), Path(cfg.models_dir)).items():
        write_text(plots_dir / name, text)
    print(f"report: {out}, {len(plots)} plots in {out.parent / 'img'}")


if __name__ == "__main__":
    main()
