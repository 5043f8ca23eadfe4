"""Demonstrations made in simulation from semantic frames, each verified by the success check."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from rndf.demos.record import Demo, write_demo
from rndf.errors import RndfError
from rndf.evaluation.relational import trial_setup
from rndf.geometry import transform_points
from rndf.io import rng_for
from rndf.objects.instance import ObjectInstance
from rndf.sim import Scene, cameras_from_config
from rndf.tasks.oracle import oracle_relation
from rndf.tasks.spec import TaskSpec
from rndf.tasks.success import check_success


def _observe(scene: Scene, bodies: Sequence[int]) -> dict[int, np.ndarray]:
    clouds = scene.observe(cameras_from_config(scene.cfg["cameras"]), bodies,
                           max_dist_from_mean=scene.cfg["max_dist_from_mean"])
    for b, c in clouds.items():
        if len(c) < 64:
            raise RndfError(f"{scene.bodies[b].name}: only {len(c)} points in view")
    return clouds


def make_demo(scene: Scene, task: TaskSpec, parents: Sequence[ObjectInstance],
              children: Sequence[ObjectInstance], index: int, seed: int, labelled: bool,
              provenance: Mapping, max_attempts: int = 20) -> Demo:
    """Demo `index`: random train instances and poses, the oracle relation, kept once it passes."""
    rng = rng_for(seed, "demos", task.name, index)
    failures = []
    for _ in range(max_attempts):
        # the same layout as an upright evaluation trial: the child on the table beside the parent
        setup = trial_setup(scene, "upright", parents, children, rng)
        parent, child = setup.parent, setup.child
        parent_start, child_start = setup.parent_pose, setup.child_pose
        child_final = parent_start @ oracle_relation(scene, parent, child, task.relation, rng)
        result = check_success(scene, parent, child, parent_start, child_final, task.success, relation=task.relation)
        if not result.success:
            failures.append(f"{parent.name}+{child.name}")
            continue
        pb = scene.add_object(parent, parent_start, fixed=True)
        cb = scene.add_object(child, child_start, fixed=True)
        try:
            start = _observe(scene, [pb, cb])
            scene.set_pose(cb, child_final)
            final = _observe(scene, [pb, cb])
        except RndfError as exc:
            failures.append(str(exc))
            continue
        finally:
            scene.remove(cb)
            scene.remove(pb)
        keypoint = None
        if labelled:
            origin, _ = child.frame(task.relation.child_frame)
            keypoint = transform_points(child_final, origin[None])[0]
        res = result.to_dict()
        res.pop("final_child_pose")
        return Demo(task=task.name, index=index, parent_id=parent.name, child_id=child.name,
                    parent_mesh=str(parent.visual_path), child_mesh=str(child.visual_path),
                    parent_start=parent_start, child_start=child_start, parent_final=parent_start,
                    child_final=child_final, parent_start_cloud=start[pb], child_start_cloud=start[cb],
                    parent_final_cloud=final[pb], child_final_cloud=final[cb], keypoint=keypoint,
                    success=res, provenance=dict(provenance))
    raise RndfError(f"{task.name} demo {index}: no pair passed the success check in {max_attempts} "
                    f"attempts ({', '.join(failures[:5])} ...); check the task's relation and the objects")


def make_demos(task: TaskSpec, parents: Sequence[ObjectInstance], children: Sequence[ObjectInstance],
               scene_cfg: Mapping, n_demos: int, seed: int, out_dir: str | Path,
               provenance: Mapping) -> list[Path]:
    """Write `out_dir/demo_<k>.mcap` for k < n_demos; demo 0 carries the keypoint x_AB."""
    out_dir = Path(out_dir)
    paths = []
    with Scene(scene_cfg) as scene:
        for i in range(n_demos):
            demo = make_demo(scene, task, parents, children, i, seed, i == 0, provenance)
            paths.append(write_demo(out_dir / f"demo_{i:03d}.mcap", demo))
    return paths
