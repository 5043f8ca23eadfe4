"""What the train-instance sweeps share: a task's evaluation config on the train split, its
instances, and the release NDFs and targets (the evaluation's own loaders)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from rndf.config_store import settings_of, to_plain
from rndf.evaluation.runner import evaluation_instances
from rndf.inference.relation import LocalizeSettings, RelationTargets
from rndf.models import NDF, load_ndf
from rndf.tasks.spec import TaskSpec

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class ReleaseOnTrain:
    cfg: DictConfig
    task: TaskSpec
    parents: list
    children: list
    parent_ndf: NDF
    child_ndf: NDF
    targets: RelationTargets
    localize: LocalizeSettings       # eval.localize


def config_on_split(task_name: str, split: str = "train") -> tuple[DictConfig, TaskSpec]:
    """The evaluation's config of `task_name` on the instances of `split`, and its task."""
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base=None):
        cfg = compose("evaluate", overrides=[f"task={task_name}", f"eval.split={split}"])
    return cfg, TaskSpec.from_config(to_plain(cfg.task))


def release_on_train(task_name: str, split: str = "train") -> ReleaseOnTrain:
    """The release files and `task_name`'s instances of `split` (train unless a benchmark that
    chooses nothing asks for another)."""
    cfg, task = config_on_split(task_name, split)
    return ReleaseOnTrain(cfg, task, evaluation_instances(cfg, "parent"), evaluation_instances(cfg, "child"),
                          load_ndf(cfg.eval.parent_checkpoint, category=task.parent),
                          load_ndf(cfg.eval.child_checkpoint, category=task.child),
                          RelationTargets.load(cfg.eval.targets, task=task.name),
                          settings_of("localize", cfg.eval.localize))
