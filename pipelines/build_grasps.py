"""Stage: the grasp target of a task's child, from its demonstrations and the child's NDF."""

from __future__ import annotations

from omegaconf import DictConfig

from pipelines._run import stage_main
from rndf.config_store import to_plain


def build(cfg: DictConfig):
    from pathlib import Path

    import torch

    from rndf.demos import read_demos
    from rndf.errors import RndfError
    from rndf.io import sha256_file
    from rndf.models import load_ndf
    from rndf.provenance import config_hash, git_revision
    from rndf.robot.grasp import build_grasp_targets
    from rndf.tasks.spec import TaskSpec

    torch.set_num_threads(int(cfg.threads))
    task = TaskSpec.from_config(to_plain(cfg.task))
    if task.grasp is None:
        raise RndfError(f"task {task.name} declares no grasp rule (conf/task/{task.name}.yaml, `grasp:`)")
    ndf = load_ndf(cfg.child_checkpoint, category=task.child_ndf)
    demos = read_demos(cfg.demos_dir, task=task.name)
    grasps = build_grasp_targets(task, ndf, demos, int(cfg.n_query), int(cfg.n_points), int(cfg.seed))
    inputs = [cfg.child_checkpoint, *(str(p) for p in sorted(Path(cfg.demos_dir).glob("demo_*.mcap")))]
    # `inputs` is what `python -m pipelines.lineage` walks
    grasps.meta.update(checkpoint_sha256=sha256_file(cfg.child_checkpoint), inputs={p: sha256_file(p) for p in inputs},
                       **git_revision(), config_sha256=config_hash(to_plain(cfg)))
    grasps.save(cfg.out_path)
    return grasps


@stage_main("build_grasps")
def main(cfg: DictConfig) -> None:
    grasps = build(cfg)
    print(f"build_grasps: {grasps.task}: {grasps.meta['n_demos']} demo grasps of the {grasps.category}, "
          f"{len(grasps.query)} query points -> {cfg.out_path}")


if __name__ == "__main__":
    main()
