"""Grasps of the child from an NDF grasp target (supp. A5): the Panda hand is the other object.

A task's `grasp` rule (conf/task/<task>.yaml) says how a demonstration grasps the child in its
canonical upright frame: `rim_pinch` puts the fingers across the wall just below the rim (a mug
on the side away from its handle, a bowl anywhere), `axis_pinch` across the body on its axis just
below the top (a bottle's neck or cap). Each demo's child, as it stood on the table before it was
placed, gets that grasp; a set of query points in the hand's frame (between the fingers and on
them), placed there, gives the child NDF's descriptors, averaged over the demos into the grasp
target. On a new child the query set is localised like any relation frame (from the demos' query
poses in the object frame the NDF predicts, plus random inits); the distinct minima are ranked by
their descriptor loss plus the A7 collision cost: the share of the hand's points below the table
top or nearer than `GraspSettings.clearance` to the other objects' observed points.

The hand frame is the Panda's `panda_grasptarget`: origin between the fingertips, z the approach
direction, y the axis the fingers close along.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from rndf.errors import RndfError
from rndf.geometry import make_pose, transform_points
from rndf.models.ndf import NDF
from rndf.objects.instance import ObjectInstance
from rndf.settings import GraspSettings, LocalizeSettings

GRASPS_FORMAT = "rndf-grasps/1"
GRASP_KINDS = ("rim_pinch", "axis_pinch")
MAX_TILT_DEG = 15.0       # a sloping wall tilts the hand with it, this far at most (the fingers clear the table)
MAX_WIDTH = 0.07          # metres: what the Panda's fingers (8 cm apart when open) close on, with room
# the hand's parts in its grasp-target frame (metres; boxes as (lo, hi)), from the URDF's links
FINGER_BOXES = (((-0.01, 0.040, -0.045), (0.01, 0.058, 0.005)), ((-0.01, -0.058, -0.045), (0.01, -0.040, 0.005)))
PALM_BOX = ((-0.025, -0.10, -0.11), (0.025, 0.10, -0.055))
CLOSING_BOX = ((-0.01, -0.036, -0.04), (0.01, 0.036, 0.005))


@dataclass(frozen=True)
class GraspRule:
    """How a demonstration grasps the child, in its canonical upright frame (task `grasp`)."""
    kind: str = "rim_pinch"        # rim_pinch | axis_pinch (see the module's docstring)
    frame: str = "rim"             # the semantic frame at the top of the child (its origin: the top's centre)
    depth: float = 0.015           # metres: the fingertips' centre this far below the frame's origin
    # degrees about the up axis from canonical +x (a mug's handle): where on the rim (rim_pinch) or
    # which way the fingers close (axis_pinch); each is a grasp of its own, localised and tried in turn
    azimuths_deg: tuple = (180.0,)
    # placing: the hand comes to the placed pose from this far away ...
    approach_distance: float = 0.08
    # ... along world up (`up`) or, for a hung child, the parent's axis from `parent_base_frame` to
    # `parent_frame` of the task's relation (`parent_axis`: off a peg along the peg)
    approach: str = "up"

    @classmethod
    def from_dict(cls, d) -> "GraspRule":
        """From a task file's `grasp:` or a saved rule (azimuths as a list there)."""
        d = dict(d)
        if "azimuths_deg" in d:
            d["azimuths_deg"] = tuple(float(a) for a in d["azimuths_deg"])
        return cls(**d)

    def check(self) -> None:
        if self.kind not in GRASP_KINDS:
            raise RndfError(f"grasp.kind must be one of {', '.join(GRASP_KINDS)}, not '{self.kind}'")
        if self.approach not in ("up", "parent_axis"):
            raise RndfError(f"grasp.approach must be up or parent_axis, not '{self.approach}'")


def hand_points(boxes: Sequence, spacing: float = 0.005) -> np.ndarray:
    """Grid points (N, 3) filling boxes given as (lo, hi) in the hand frame."""
    out = []
    for lo, hi in boxes:
        axes = [np.arange(a, b + 1e-9, spacing) for a, b in zip(lo, hi)]
        out.append(np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3))
    return np.concatenate(out)


def hand_query_points(n: int, seed: int) -> np.ndarray:
    """The grasp query set (n, 3) in the hand frame: two thirds uniform between the open fingers,
    the rest on the fingers and the palm's underside, drawn from `seed`."""
    rng = np.random.default_rng(seed)
    n_in = (2 * n) // 3
    lo, hi = (np.asarray(b) for b in CLOSING_BOX)
    inside = lo + rng.random((n_in, 3)) * (hi - lo)
    parts = [*FINGER_BOXES, ((PALM_BOX[0][0], -0.04, -0.06), (PALM_BOX[1][0], 0.04, -0.055))]
    which = rng.integers(len(parts), size=n - n_in)
    rest = np.array([np.asarray(parts[w][0]) + rng.random(3) * (np.asarray(parts[w][1]) - np.asarray(parts[w][0]))
                     for w in which]).reshape(-1, 3)
    return np.concatenate([inside, rest])


def _hand_rotation(approach: np.ndarray, closing: np.ndarray) -> np.ndarray:
    z = approach / np.linalg.norm(approach)
    y = closing - (closing @ z) * z
    y /= np.linalg.norm(y)
    return np.stack([np.cross(y, z), y, z], axis=1)


def _wall_between(mesh, origin: np.ndarray, u: np.ndarray, z: float, kind: str, name: str) -> tuple[float, float]:
    """(outer, inner) distances along u from the axis of the two surfaces the fingers close on at height z."""
    far = float(np.linalg.norm(mesh.extents)) + 0.1
    start = np.array([origin[0], origin[1], z]) + far * u
    hits, _, _ = mesh.ray.intersects_location([start], [-u])
    if len(hits) < 2:
        raise RndfError(f"{name}: a horizontal ray at height {z:.3f} m meets {len(hits)} of its surfaces; "
                        f"the grasp rule ({kind}) needs two")
    r = np.sort((hits[:, :2] - origin[:2]) @ u[:2])[::-1]     # along u from the outside in
    return (r[0], r[1]) if kind == "rim_pinch" else (r[0], r[-1])


def rule_grasp(inst: ObjectInstance, rule: GraspRule, azimuth_deg: float | None = None) -> np.ndarray:
    """The demonstration grasp of `inst` (4x4 hand pose in its canonical frame) by `rule` at one of
    its azimuths (None: the first): the
    fingertips' centre `rule.depth` below the top, midway between the two surfaces a horizontal ray
    meets there, the pads parallel to the wall (the hand pointing down along it: straight down at a
    vertical wall, tilted at a bowl's); `RndfError` when that is wider than the fingers open."""
    import trimesh

    origin, _ = inst.frame(rule.frame)
    mesh = trimesh.load(inst.visual_path, force="mesh", process=False)
    a = np.deg2rad(float(rule.azimuths_deg[0] if azimuth_deg is None else azimuth_deg))
    u = np.array([np.cos(a), np.sin(a), 0.0])
    z = float(origin[2]) - rule.depth
    outer, inner = _wall_between(mesh, origin, u, z, rule.kind, inst.name)
    width = outer - inner
    if width > MAX_WIDTH:
        raise RndfError(f"{inst.name}: the {rule.kind} grasp closes on {width * 100:.1f} cm, wider than the "
                        f"Panda's fingers take ({MAX_WIDTH * 100:.0f} cm); change the task's grasp rule")
    centre = np.array([origin[0], origin[1], z]) + 0.5 * (outer + inner) * u
    down = np.array([0.0, 0.0, -1.0])
    if rule.kind == "rim_pinch":     # the wall's slope from the midpoints 4 mm above and below
        (o1, i1), (o2, i2) = (_wall_between(mesh, origin, u, z + dz, rule.kind, inst.name) for dz in (0.004, -0.004))
        inward = max(0.0, 0.5 * ((o1 + i1) - (o2 + i2)))
        tilt = min(np.arctan2(inward, 0.008), np.deg2rad(MAX_TILT_DEG))
        down = np.array([0.0, 0.0, -np.cos(tilt)]) - np.sin(tilt) * u
    return make_pose(_hand_rotation(down, u), centre)


@dataclass
class GraspTargets:
    """A task's grasp target: the query set in the hand frame and the child NDF's mean descriptors there."""
    task: str
    category: str
    rule: GraspRule
    query: np.ndarray              # (M, 3) hand frame
    target: np.ndarray             # (A, M, D): per azimuth of the rule
    distance: np.ndarray           # (A, M) metres: mean distance of each query point to the demos' child clouds
    frame_query: np.ndarray | None  # (A, n_demos, 4, 4): the hand pose in each demo's predicted object frame
    place_offset: np.ndarray       # (3,) the approach waypoint's offset from the placed hand, child-final frame
    meta: dict = field(default_factory=dict)

    def save(self, path: str | Path) -> None:
        from rndf.models.checkpoint import save_payload

        payload = {"format": GRASPS_FORMAT, "task": self.task, "category": self.category, "rule": asdict(self.rule),
                   "meta": self.meta}
        for key in ("query", "target", "distance", "frame_query", "place_offset"):
            if getattr(self, key) is not None:
                payload[key] = torch.as_tensor(getattr(self, key), dtype=torch.float32)
        save_payload(path, payload)

    @classmethod
    def load(cls, path: str | Path, task: str | None = None) -> "GraspTargets":
        from rndf.models.checkpoint import read_task_payload

        p = read_task_payload(path, GRASPS_FORMAT, "grasp targets",
                              "build them (python -m pipelines.build_grasps task=<task>)", task)
        arr = {k: (p[k].double().numpy() if k in p else None)
               for k in ("query", "target", "distance", "frame_query", "place_offset")}
        return cls(p["task"], p["category"], GraspRule.from_dict(p["rule"]), meta=p["meta"], **arr)

    def check_model(self, ndf: NDF) -> None:
        if ndf.category != self.category:
            raise RndfError(f"grasp targets of {self.task} need a {self.category} NDF, got a {ndf.category} NDF")
        built_with = self.meta.get("checkpoint_sha256")
        loaded = getattr(ndf, "metadata", {}).get("checkpoint_sha256")
        if built_with and loaded and built_with != loaded:
            raise RndfError(f"grasp targets of {self.task} were built with another {self.category} NDF (sha256 "
                            f"{built_with[:12]}, this one {loaded[:12]}); rebuild them "
                            f"(python -m pipelines.build_grasps task={self.task})")


def _encode_frame(ndf: NDF, points: np.ndarray) -> np.ndarray | None:
    from rndf.inference.localize import predicted_frame

    if ndf.frame_head is None:
        return None
    dtype, device = next(ndf.parameters()).dtype, next(ndf.parameters()).device
    with torch.no_grad():
        enc = ndf.encode(torch.as_tensor(points, dtype=dtype, device=device)[None])
    return predicted_frame(ndf, enc)


def place_direction(task, parent: ObjectInstance, parent_pose: np.ndarray, child: ObjectInstance,
                    child_pose: np.ndarray) -> np.ndarray:
    """World direction (3,) the placing hand comes from in a demonstration: up, or out along the
    parent's axis (of the peg nearest the child's relation frame, `rndf.tasks.placement.peg_frames`)."""
    from rndf.tasks.placement import peg_frames

    if task.grasp.approach == "up":
        return np.array([0.0, 0.0, 1.0])
    point = transform_points(child_pose, child.frame(task.relation.child_frame)[0][None])[0]
    best = None
    for b, t in peg_frames(task.relation, parent):
        base, tip = (transform_points(parent_pose, parent.frame(name)[0][None])[0] for name in (b, t))
        d = tip - base
        s = np.clip((point - base) @ d / (d @ d), 0.0, 1.0)
        miss = float(np.linalg.norm(base + s * d - point))
        if best is None or miss < best[0]:
            best = (miss, d / np.linalg.norm(d))
    return best[1]


def build_grasp_targets(task, ndf: NDF, demos: Sequence, n_query: int, n_points: int, seed: int) -> GraspTargets:
    """The grasp target of `task` (its `grasp` rule, `rndf.tasks.spec.TaskSpec.grasp`) from its demos:
    each demo's child where it stood before placing, grasped by the rule at each of its azimuths."""
    from rndf.inference.relation import _subsample, cloud_distances, descriptors_at

    rule = task.grasp
    query = hand_query_points(n_query, seed)
    rng = np.random.default_rng(seed)
    A = len(rule.azimuths_deg)
    targets, distances, frames = ([[] for _ in range(A)] for _ in range(3))
    offsets, grasps = [], {}
    for demo in demos:
        child = ObjectInstance.load(Path(demo.child_mesh).with_suffix(".json"))
        parent = ObjectInstance.load(Path(demo.parent_mesh).with_suffix(".json"))
        cloud = _subsample(demo.child_start_cloud, n_points, rng)
        frame = _encode_frame(ndf, cloud)
        grasps[int(demo.index)] = []
        for a, azimuth in enumerate(rule.azimuths_deg):
            hand = demo.child_start @ rule_grasp(child, rule, azimuth)
            world_query = transform_points(hand, query)
            targets[a].append(descriptors_at(ndf, cloud, world_query))
            distances[a].append(cloud_distances(cloud, world_query))
            if frame is not None:
                frames[a].append(np.linalg.inv(frame) @ hand)
            grasps[int(demo.index)].append(hand.tolist())
        direction = place_direction(task, parent, demo.parent_final, child, demo.child_final)
        offsets.append(demo.child_final[:3, :3].T @ (rule.approach_distance * direction))
    offset = np.mean(offsets, axis=0)
    offset *= rule.approach_distance / max(np.linalg.norm(offset), 1e-9)
    return GraspTargets(task.name, task.child_ndf, rule, query, np.mean(targets, axis=1), np.mean(distances, axis=1),
                        np.array(frames) if frames[0] else None, offset,
                        meta={"n_demos": len(demos), "seed": int(seed), "n_points": int(n_points),
                              "demo_grasps": grasps})


@dataclass
class GraspCandidates:
    """Grasps localised on one child cloud, best first: world hand poses and what ranked them."""
    poses: np.ndarray              # (k, 4, 4)
    losses: np.ndarray             # (k,) descriptor loss
    collision: np.ndarray          # (k,) share of the hand's points in the table or another object
    scores: np.ndarray             # (k,) loss + collision_weight x collision
    seconds: float = 0.0


def collision_share(hand_poses: np.ndarray, others: np.ndarray | None, table_z: float | None,
                    clearance: float) -> np.ndarray:
    """(n,) the share of the hand's points (fingers and palm) below the table top or nearer than
    `clearance` to any of the other objects' points, for each of the hand poses (n, 4, 4)."""
    pts = hand_points([*FINGER_BOXES, PALM_BOX])
    tree = cKDTree(others) if others is not None and len(others) else None
    out = []
    for T in hand_poses:
        w = transform_points(T, pts)
        bad = np.zeros(len(w), bool)
        if table_z is not None:
            bad |= w[:, 2] < table_z
        if tree is not None:
            bad |= tree.query(w, distance_upper_bound=clearance)[0] < clearance
        out.append(bad.mean())
    return np.asarray(out, float)


def localize_grasps(ndf: NDF, targets: GraspTargets, points: np.ndarray, s: GraspSettings, seed: int,
                    others: np.ndarray | None = None, table_z: float | None = None) -> GraspCandidates:
    """The best distinct grasps (world hand poses) of the child observed as `points` (N, 3), up to
    `s.k` per azimuth of the rule, best first by score; `others`: the other objects' observed
    points, `table_z`: the support plane (the A7 cost)."""
    import time

    from rndf.inference.relation import distinct_minima, localize

    t0 = time.perf_counter()
    targets.check_model(ndf)
    # the localisation poses a zero-mean query set: the hand set's centroid c is its origin there
    c = targets.query.mean(0)
    poses, losses, collision, scores = [], [], [], []
    for a in range(len(targets.target)):
        frames = None if targets.frame_query is None else targets.frame_query[a]
        ls = LocalizeSettings(n_inits=s.random_inits + (0 if frames is None else len(frames)), n_iters=s.n_iters,
                              lr=s.lr, n_points=s.n_points, surface_weight=s.surface_weight,
                              frame_inits=0 if frames is None else len(frames))
        res = localize(ndf, points, targets.query - c, targets.target[a], ls, seed + a, distance=targets.distance[a],
                       frames=None if frames is None else frames @ make_pose(None, c))
        res.init_poses = res.init_poses @ make_pose(None, -c)
        hit = collision_share(res.init_poses, others, table_z, s.clearance)
        res.init_scores = np.asarray(res.init_losses, float) + s.collision_weight * hit
        keep = distinct_minima(res, s.k, s.min_distance, s.min_angle_deg)
        poses += list(res.init_poses[keep])
        losses += list(np.asarray(res.init_losses, float)[keep])
        collision += list(hit[keep])
        scores += list(res.init_scores[keep])
    order = np.argsort(scores, kind="stable")
    return GraspCandidates(np.asarray(poses)[order], np.asarray(losses)[order], np.asarray(collision)[order],
                           np.asarray(scores)[order], time.perf_counter() - t0)


def grasp_error(hand: np.ndarray, child: ObjectInstance, child_pose: np.ndarray, rule: GraspRule) -> dict:
    """How far a localised grasp (world hand pose) lies from the rule's grasps of this instance:
    height and radius of the fingertips' centre against the nearest of the rule's azimuths (on a
    round rim any azimuth holds as well), the hand's tilt from the child's down axis, and its
    rotation from that nearest rule grasp."""
    refs = [child_pose @ rule_grasp(child, rule, a) for a in rule.azimuths_deg]
    ref = min(refs, key=lambda R: np.linalg.norm(R[:3, 3] - hand[:3, 3]))
    local = np.linalg.solve(child_pose, np.append(hand[:3, 3], 1.0))[:3]
    ref_local = np.linalg.solve(child_pose, np.append(ref[:3, 3], 1.0))[:3]
    origin, _ = child.frame(rule.frame)
    radial = lambda v: np.linalg.norm(v[:2] - origin[:2])    # noqa: E731
    dz = float(local[2] - ref_local[2])
    dr = float(radial(local) - radial(ref_local))
    tilt = float(np.degrees(np.arccos(np.clip(-hand[:3, 2] @ child_pose[:3, 2], -1, 1))))
    return {"height": dz, "radial": dr, "position": float(np.hypot(dz, dr)), "tilt_deg": tilt,
            "rotation_deg": float(np.degrees(Rotation.from_matrix(ref[:3, :3].T @ hand[:3, :3]).magnitude()))}
