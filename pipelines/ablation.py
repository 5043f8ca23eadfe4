"""Stage: the ablation of one task (paper Fig. 5a): one demo; several demos without alignment;
with alignment; with alignment + EBM refinement, per pose mode, on the same trials.

A variant whose target settings are the task's release construction (conf/build_targets.yaml
with the task's `targets:`) evaluates the release targets; variants with the same settings share
one build (kept by a rerun when the same settings, inputs and code built it). Each (targets,
pose) is localised once: a variant whose targets and pose an earlier variant localised takes
that run's localisations of the same trials (`eval.predictions_from`),
and the release targets' localisations are `release_localisations` (`{pose}` filled in: the DVC
`evaluate` stage's runs of the same trials), so only variants with targets of their own localise.

Writes `<out_dir>/ablation.json` (success rates per variant and pose, with the per-criterion
rates), `ablation.csv` (for `dvc plots`), `table.md`, and the ablation targets and each
evaluation's own outputs under `<out_dir>/runs/`.
"""

from __future__ import annotations

import time
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from pipelines._run import stage_main


def _compose(name: str, overrides: list[str]) -> DictConfig:
    from hydra import compose

    return compose(config_name=name, overrides=overrides)


def run_ablation(cfg: DictConfig) -> dict:
    from pipelines.build_targets import build, built_by
    from rndf.evaluation.runner import evaluate
    from rndf.evaluation.relational import markdown_table
    from rndf.io import atomic_path, write_json

    out = Path(cfg.out_dir)
    runs = out / "runs"
    base = [f"task={cfg.task.name}", f"profile={cfg.profile.name}", f"seed={cfg.seed}", f"data_root={cfg.data_root}"]
    results, rows, table = {}, ["variant,pose,success_rate,n_trials"], []
    release = _compose("build_targets", base)       # how the release targets are built for this task
    built: dict[tuple, str] = {}
    release_targets = f"models/targets_{cfg.task.name}.pt"
    localised: dict[tuple, str] = {}     # (targets, pose) -> the run that localised them
    for name, variant in cfg.variants.items():
        targets = release_targets
        if variant.targets is not None:
            changes = OmegaConf.to_container(variant.targets)
            extra = tuple(f"{k}={v}" for k, v in changes.items())
            if any(release.get(k) != v for k, v in changes.items()) and extra not in built:
                built[extra] = str(runs / f"targets_{name}.pt")
                build_cfg = _compose("build_targets", [*base, *extra, f"out_path={built[extra]}"])
                if not built_by(build_cfg):     # a rerun (after a kill) keeps targets already built
                    build(build_cfg)
            # the release's own construction (or one built for an earlier variant) is reused
            targets = built.get(extra, targets)
        for pose in cfg.poses:
            reuse = localised.get((targets, pose))
            if reuse is None and targets == release_targets and cfg.release_localisations:
                reuse = str(cfg.release_localisations).format(pose=pose)
            localised.setdefault((targets, pose), reuse or f"{runs}/{name}_{pose}")
            reused = [f"eval.predictions_from={reuse}"] if reuse else []
            m = evaluate(_compose("evaluate", [*base, *reused, f"eval.method={variant.method}", f"eval.pose={pose}",
                                               f"eval.n_trials={cfg.n_trials}", f"eval.seed={cfg.eval_seed}",
                                               f"eval.targets={targets}", f"eval.out_dir={runs}/{name}_{pose}",
                                               # the paper's components alone: the demo patches belong to the
                                               # release targets' alignment, not to a variant's
                                               "eval.local_registration.enabled=false",
                                               *cfg.eval_overrides]))
            m.pop("table")
            m["variant"] = name
            results.setdefault(name, {})[pose] = {k: m[k] for k in ("success_rate", "rates", "failures",
                                                                   "n_trials", "seconds_per_trial")}
            rows.append(f"{name},{pose},{m['success_rate']:.4f},{m['n_trials']}")
            table.append({**m, "method": f"{name} ({variant.method})"})
    write_json(out / "ablation.json", {"task": cfg.task.name, "variants": results})
    with atomic_path(out / "ablation.csv") as tmp:
        tmp.write_text("\n".join(rows) + "\n")
    text = markdown_table(table)
    with atomic_path(out / "table.md") as tmp:
        tmp.write_text(text + "\n")
    return {"variants": results, "table": text}


@stage_main("ablation")
def main(cfg: DictConfig) -> None:
    t0 = time.perf_counter()
    res = run_ablation(cfg)
    print(res["table"])
    print(f"ablation: {cfg.task.name} in {time.perf_counter() - t0:.0f} s -> {cfg.out_dir}/ablation.json")


if __name__ == "__main__":
    main()
