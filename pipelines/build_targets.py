"""Stage: target descriptors of a task from its demonstrations and the two categories' NDFs."""

from __future__ import annotations

import time

from omegaconf import DictConfig

from pipelines._run import stage_main
from rndf.config_store import settings_of, to_plain


def demo_keypoint(demo, task):
    """x_AB of any demo, as make_demos labels demo 0: the child's relation frame origin, placed."""
    from pathlib import Path

    from rndf.geometry import transform_points
    from rndf.objects.instance import ObjectInstance

    child = ObjectInstance.load(Path(demo.child_mesh).with_suffix(".json"))
    origin, _ = child.frame(task.relation.child_frame)
    return transform_points(demo.child_final, origin[None])[0]


def build(cfg: DictConfig):
    import torch

    from rndf.demos import read_demos
    from rndf.errors import RndfError
    from rndf.inference.relation import build_targets
    from rndf.io import sha256_file
    from rndf.models import load_ndf
    from rndf.tasks.spec import TaskSpec

    torch.set_num_threads(int(cfg.threads))
    task = TaskSpec.from_config(to_plain(cfg.task))
    parent = load_ndf(cfg.parent_checkpoint, category=task.parent_ndf)
    child = load_ndf(cfg.child_checkpoint, category=task.child_ndf)
    demos = read_demos(cfg.demos_dir, task=task.name)
    if cfg.n_demos is not None:
        demos = demos[:int(cfg.n_demos)]
    if cfg.attach_only:
        return _attach(cfg, task, demos, parent, child)
    keypoints = None
    if cfg.alignment == "keypoints":
        keypoints = [demo_keypoint(d, task) for d in demos]
    elif cfg.alignment != "rounds":
        raise RndfError(f"alignment must be rounds or keypoints, not '{cfg.alignment}'")
    recorder = None
    if cfg.record:
        from rndf.recording.rerun_targets import TargetsRecorder

        recorder = TargetsRecorder(cfg.record_path)
    targets = build_targets(task.name, parent, child, demos, int(cfg.n_query), float(cfg.query_std),
                            int(cfg.rounds), settings_of("localize", cfg.localize),
                            seed=int(cfg.seed), recorder=recorder, keypoints=keypoints,
                            align_on=str(cfg.align_on), clouds_from=str(cfg.clouds_from))
    if recorder is not None:
        print(f"build_targets: recorded the alignment to {recorder.close()}")
    from rndf.provenance import config_hash, git_revision, source_hash

    # `inputs` is what `python -m pipelines.lineage` walks
    targets.meta.update(parent_checkpoint_sha256=sha256_file(cfg.parent_checkpoint),
                        child_checkpoint_sha256=sha256_file(cfg.child_checkpoint),
                        inputs={p: sha256_file(p) for p in _inputs(cfg)}, **git_revision(),
                        config_sha256=config_hash(to_plain(cfg)),
                        source_sha256=source_hash())
    targets.save(cfg.out_path)
    return targets


def _inputs(cfg: DictConfig) -> list[str]:
    from pathlib import Path

    demo_paths = sorted(Path(cfg.demos_dir).glob("demo_*.mcap"))
    if cfg.n_demos is not None:
        demo_paths = demo_paths[:int(cfg.n_demos)]
    return [cfg.parent_checkpoint, cfg.child_checkpoint, *(str(p) for p in demo_paths)]


def built_by(cfg: DictConfig) -> bool:
    """Whether cfg.out_path already holds what build(cfg) would write: targets built with the same
    config, from inputs with the same hashes, by the same code (the sources' hash)."""
    from pathlib import Path

    from rndf.errors import RndfError
    from rndf.inference.relation import RelationTargets
    from rndf.io import sha256_file
    from rndf.provenance import config_hash, source_hash

    if not Path(cfg.out_path).is_file():
        return False
    try:
        meta = RelationTargets.load(cfg.out_path, task=cfg.task.name).meta
    except RndfError:
        return False
    inputs = _inputs(cfg)
    return (meta.get("config_sha256") == config_hash(to_plain(cfg))
            and meta.get("source_sha256") == source_hash()
            and all(Path(p).is_file() for p in inputs)
            and meta.get("inputs") == {p: sha256_file(p) for p in inputs})


def _attach(cfg: DictConfig, task, demos, parent, child):
    """attach_only=true: existing targets get the query distances and frames they lack (built
    before those existed), without re-running the alignment; descriptors stay as they are."""
    from rndf.inference.relation import RelationTargets, attach_query_distances, attach_query_frames
    from rndf.provenance import git_revision

    targets = RelationTargets.load(cfg.out_path, task=task.name)
    n_points = int(cfg.localize.n_points)
    if targets.distance_parent is None or targets.distance_child is None:
        attach_query_distances(targets, demos, n_points)
        targets.meta["query_distances_attached"] = git_revision()
    if targets.frame_query_parent is None and targets.frame_query_child is None:
        attach_query_frames(targets, demos, parent, child, n_points)
        targets.meta["query_frames_attached"] = git_revision()
    targets.save(cfg.out_path)
    return targets


@stage_main("build_targets")
def main(cfg: DictConfig) -> None:
    import numpy as np

    t0 = time.perf_counter()
    targets = build(cfg)
    if cfg.attach_only:
        frames = [len(f) if f is not None else 0 for f in (targets.frame_query_parent, targets.frame_query_child)]
        print(f"build_targets: {targets.task}: query distances (median parent "
              f"{np.median(targets.distance_parent):.4f} m, child {np.median(targets.distance_child):.4f} m) "
              f"and query frames ({frames[0]} parent, {frames[1]} child) -> {cfg.out_path}")
        return
    last = targets.meta["alignment_losses"][-1] if targets.meta["alignment_losses"] else []
    print(f"build_targets: {targets.task}: {targets.meta['n_demos']} demos, {targets.meta['rounds']} rounds "
          f"(last-round losses {', '.join(f'{v:.4f}' for v in last)}) in {time.perf_counter() - t0:.1f} s "
          f"-> {cfg.out_path}")


if __name__ == "__main__":
    main()
