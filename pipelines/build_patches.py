"""Stage: the demos' patches around the query set, for the local registration of the query frames."""

from __future__ import annotations

from omegaconf import DictConfig

from pipelines._run import stage_main
from rndf.config_store import to_plain


def build(cfg: DictConfig):
    from pathlib import Path

    from rndf.demos import read_demos
    from rndf.inference.local_registration import build_patches
    from rndf.inference.relation import RelationTargets
    from rndf.io import sha256_file
    from rndf.provenance import config_hash, git_revision
    from rndf.tasks.spec import TaskSpec

    task = TaskSpec.from_config(to_plain(cfg.task))
    targets = RelationTargets.load(cfg.targets, task=task.name)
    demos = read_demos(cfg.demos_dir, task=task.name)
    patches = build_patches(targets, demos, float(cfg.radius), float(cfg.voxel),
                            None if cfg.child_radius is None else float(cfg.child_radius))
    inputs = [cfg.targets, *(str(p) for p in sorted(Path(cfg.demos_dir).glob("demo_*.mcap")))]
    # `inputs` is what `python -m pipelines.lineage` walks
    patches.meta.update(inputs={p: sha256_file(p) for p in inputs}, **git_revision(),
                        config_sha256=config_hash(to_plain(cfg)))
    patches.save(cfg.out_path)
    return patches


@stage_main("build_patches")
def main(cfg: DictConfig) -> None:
    patches = build(cfg)
    sizes = [len(p) for role in ("parent", "child") for p in patches.of(role) if len(p)]
    print(f"build_patches: {patches.task}: {len(patches.parent)} demos, {min(sizes)}-{max(sizes)} points per patch "
          f"within {patches.meta['radii']} m -> {cfg.out_path}")


if __name__ == "__main__":
    main()
