"""What a trial's method observes (`eval.observation`).

- `segmented` (the paper's simulated setting): one cloud per object from the simulator's
  segmentation masks, the two objects alone on the table.
- `scene`: the fused depth of the whole scene, the table included, with `eval.distractors` other
  objects on the table; the objects are found by `rndf.perception.segment` and the parent and the
  child told apart by `rndf.perception.roles`, without the simulator's labels. The labels only
  measure the result afterwards (`steps.segmentation` of the trial's record: the clusters, each
  role's cluster and its precision and recall against the true object's points); a trial whose
  parent or child cluster is mostly another object fails as `segmentation`.

Distractors are instances (of the evaluation's split) of the categories neither role has,
upright at random yaws, placed where their footprint keeps `DISTRACTOR_GAP` from every other
object's; they are drawn from a stream of their own, so a trial's parent, child and poses are the
same at any number of distractors. They stand on the table when the scene is observed and while
the placed child settles (`no_distractor_contact`: it must touch none of them).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from rndf.config_store import settings_of
from rndf.errors import RndfError
from rndf.geometry import make_pose, yaw_rotation
from rndf.sim import DepthViews, cameras_from_config

OBSERVATIONS = ("segmented", "scene")
DISTRACTOR_GAP = 0.03          # metres between footprints
_TRIES = 200


def _footprint(inst) -> float:
    """The radius (metres) of a circle about the instance's frame that holds its footprint."""
    lo, hi = (np.asarray(b, float) for b in inst.meta["bounds"])
    return float(np.linalg.norm(np.maximum(np.abs(lo[:2]), np.abs(hi[:2]))))


def place_distractors(scene, setup, pool, k: int, rng: np.random.Generator) -> tuple:
    """k (instance, pose) pairs on the table, apart from the parent, the child and each other."""
    if k <= 0:
        return ()
    if not pool:
        raise RndfError("eval.distractors > 0 needs instances of a category neither role has")
    x0, y0 = scene.cfg["table"]["center"]
    taken = [(setup.parent_pose[:2, 3], _footprint(setup.parent)), (setup.child_pose[:2, 3], _footprint(setup.child))]
    out = []
    for _ in range(k):
        inst = pool[int(rng.integers(len(pool)))]
        r = _footprint(inst)
        for _ in range(_TRIES):
            xy = np.array([x0 + rng.uniform(-0.32, 0.32), y0 + rng.uniform(-0.3, 0.36)])
            if all(np.linalg.norm(xy - c) >= r + rc + DISTRACTOR_GAP for c, rc in taken):
                break
        else:
            raise RndfError(f"no room on the table for distractor {inst.name} ({len(out)} placed)")
        taken.append((xy, r))
        out.append((inst, make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (*xy, scene.table_top))))
    return tuple(out)


@dataclass
class SceneObserver:
    """eval.observation=scene: the distractor pool and count, the segmentation settings, and the
    relation whose localisation tells the roles apart (`rndf.perception.roles.roles_of`)."""
    pool: list
    distractors: int
    segmentation: object               # rndf.perception.segment.SegmentationConfig
    relation: object                   # rndf.inference.relation.Relation

    def setup(self, scene, setup, rng):
        return replace(setup, distractors=place_distractors(scene, setup, self.pool, self.distractors, rng))

    def observe(self, scene, setup, seed: int):
        """(parent cloud, child cloud, DepthViews labelled by the segmentation, segmentation record)."""
        from rndf.perception.roles import roles_of
        from rndf.perception.segment import segment_scene

        bodies = {scene.add_object(setup.parent, setup.parent_pose, fixed=True): "parent",
                  scene.add_object(setup.child, setup.child_pose, fixed=True): "child"}
        for inst, pose in setup.distractors:
            bodies[scene.add_object(inst, pose, fixed=True)] = "distractor"
        cams = cameras_from_config(scene.cfg["cameras"])
        try:
            cloud = scene.observe_scene(cams)
        finally:
            for b in bodies:
                scene.remove(b)
        points, truth, pixels = cloud.points, cloud.bodies, cloud.pixels
        x0, y0 = scene.cfg["table"]["center"]
        seg = segment_scene(points, self.segmentation, seed, centre=(x0, y0))
        assignment = roles_of(self.relation, seg.clusters, seed)
        record = {"n_clusters": len(seg.clusters), "counts": seg.counts, "roles": assignment.record(),
                  "distractors": [inst.name for inst, _ in setup.distractors]}
        role_body = {role: b for b, role in bodies.items() if role != "distractor"}
        for role, k in assignment.clusters.items():
            mine = truth[seg.indices[k]] == role_body[role]
            record[f"{role}_precision"] = float(mine.mean())
            record[f"{role}_recall"] = float(mine.sum() / max(1, (truth == role_body[role]).sum()))
        record["correct"] = all(record[f"{r}_precision"] > 0.5 for r in ("parent", "child"))
        labels = np.where(cloud.seg >= 0, -1, -2)
        roles = {"parent": 0, "child": 1, "obstacle": 2}
        named = {k: role for role, k in assignment.clusters.items()}
        for k in range(len(seg.clusters)):     # the clusters neither role got: the child keeps clear of them
            px = pixels[seg.indices[k]]
            labels[px[:, 0], px[:, 1], px[:, 2]] = roles[named.get(k, "obstacle")]
        views = DepthViews(tuple(cams), cloud.depth, labels, roles)
        clouds = {role: seg.clusters[k] for role, k in assignment.clusters.items()}
        return clouds["parent"], clouds["child"], views, record


def distractor_pool(cfg, task) -> list:
    """The evaluation split's instances of every category neither role has nor is described by
    (a multi-peg rack's task has no rack among its distractors)."""
    from pathlib import Path

    from rndf import CATEGORIES
    from rndf.objects.instance import list_instances

    pool = []
    for category in CATEGORIES:
        if category not in (task.parent, task.child, task.parent_ndf, task.child_ndf):
            pool += list_instances(Path(cfg.objects_dir) / category, cfg.eval.split)
    return pool


def build_observer(cfg, task):
    """None for eval.observation=segmented (`rndf.evaluation.relational`'s own observation), else a
    `SceneObserver`."""
    kind = str(cfg.eval.observation)
    if kind not in OBSERVATIONS:
        raise RndfError(f"eval.observation must be one of {', '.join(OBSERVATIONS)}, not '{kind}'")
    if kind == "segmented":
        if int(cfg.eval.distractors) > 0:
            raise RndfError("eval.distractors > 0 needs eval.observation=scene (segmented clouds have no clutter)")
        return None
    from rndf.evaluation.predictors import relation_from_config

    return SceneObserver(distractor_pool(cfg, task), int(cfg.eval.distractors),
                         settings_of("segmentation", cfg.eval.segmentation),
                         relation_from_config(cfg, task))
