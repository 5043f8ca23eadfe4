"""Local registration of the localised query frames: ICP of the demos' geometry around x_AB.

The descriptor field finds the interaction region on a new instance from any pose, but only to
about 1-3 cm (docs/ndf.md, "The keypoint gate"), while a bowl must sit within ~1 cm of a mug
rim's axis. Each demo k carries the query set at a pose P_k on its objects (the targets'
alignment: `meta.demo_query_poses`), so the demo's points near the query set, in the query frame
(P_k^-1 applied), form a *patch* per object: the part the query set is meant to lie on. Placed on
the test object by the localised pose T, a patch should cover the test cloud; Open3D's ICP
(coarse to fine correspondence distances; by default the translation alone) moves it by D
onto the observed points. Done for both objects with the same demo, the demo's own relation is carried over and
its query pose cancels (`refine_relation`).

The shapes differ between instances, so a patch fits in a least-squares sense: symmetric parts
(a rim, a bowl, a bottle's bottom) are centred on each other, which is what a placement needs,
as long as the correspondence distance stays above the shape difference. A registration that
moves a frame more than `max_shift` or turns it more than `max_rotation_deg` is rejected.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import torch

from rndf.errors import RndfError
from rndf.geometry import transform_points
from rndf.settings import ROLES, LocalRegistrationSettings

PATCHES_FORMAT = "rndf-patches/1"
MIN_PATCH_POINTS = 20


@dataclass
class DemoPatches:
    """Per demo and role, the demo's observed points within `radius` of its query origin, in the
    query frame; `demos` names them (targets' `meta.demos`)."""
    task: str
    radius: float
    parent: list[np.ndarray]
    child: list[np.ndarray]
    demos: list[str] = field(default_factory=list)
    meta: dict = field(default_factory=dict)

    def of(self, role: str) -> list[np.ndarray]:
        if role not in ROLES:
            raise RndfError(f"local registration roles are parent and child, not '{role}'")
        return self.parent if role == "parent" else self.child

    def save(self, path: str | Path) -> None:
        payload = {"format": PATCHES_FORMAT, "task": self.task, "radius": self.radius, "demos": self.demos,
                   "meta": self.meta,
                   **{role: [torch.as_tensor(p, dtype=torch.float32) for p in self.of(role)] for role in ROLES}}
        from rndf.models.checkpoint import save_payload

        save_payload(path, payload)

    @classmethod
    def load(cls, path: str | Path, task: str | None = None) -> "DemoPatches":
        from rndf.models.checkpoint import read_task_payload

        p = read_task_payload(path, PATCHES_FORMAT, "demo patches",
                              "build them (python -m pipelines.build_patches task=<task>)", task)
        return cls(p["task"], float(p["radius"]), *([t.double().numpy() for t in p[role]] for role in ROLES),
                   list(p["demos"]), p["meta"])


def build_patches(targets, demos: Sequence, radius: float = 0.05, voxel: float = 0.003,
                  child_radius: float | None = None) -> DemoPatches:
    """The demos' patches at the query poses the targets' alignment found (`targets.meta`), from
    the same clouds the targets were built from (`clouds_from`), downsampled to `voxel`; the
    child's within `child_radius` when given (a large one: the whole child)."""
    m = targets.meta
    names = [f"{d.task}/{d.index}:{d.parent_id}+{d.child_id}" for d in demos]
    if names != list(m.get("demos", [])):
        raise RndfError(f"targets of {targets.task} were built from the demos {m.get('demos')}, these are "
                        f"{names}: build the patches from the same demo directory")
    poses = {int(k): np.asarray(v, float) for k, v in m["demo_query_poses"].items()}
    radii = {"parent": radius, "child": radius if child_radius is None else child_radius}
    out = {role: [] for role in ROLES}
    for k, d in enumerate(demos):
        if k not in poses:
            raise RndfError(f"targets of {targets.task} have no query pose for demo {k}")
        inv = np.linalg.inv(poses[k])
        for role, cloud in zip(ROLES, d.placed_clouds(m.get("clouds_from", "final"))):
            local = _downsample(transform_points(inv, cloud), voxel)
            patch = local[np.linalg.norm(local, axis=1) <= radii[role]]
            # a demo that observed too little there (a container's hidden floor) gives no patch
            out[role].append(patch if len(patch) >= MIN_PATCH_POINTS else np.zeros((0, 3)))
    for role in ROLES:
        if not any(len(p) for p in out[role]):
            raise RndfError(f"{targets.task}: no demo has {MIN_PATCH_POINTS} {role} points within {radii[role]} m of "
                            "the query set; build the patches with a larger radius")
    return DemoPatches(targets.task, radius, out["parent"], out["child"], names,
                       {"voxel": voxel, "clouds_from": m.get("clouds_from", "final"), "radii": radii,
                        "empty": {role: [k for k, p in enumerate(out[role]) if not len(p)] for role in ROLES}})


def _downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    import open3d as o3d

    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=np.float64)))
    return np.asarray(pc.voxel_down_sample(voxel).points)


@dataclass
class FrameRefinement:
    pose: np.ndarray               # the refined query pose (the localised one where rejected)
    accepted: bool
    demo: int | None               # the chosen demo (None when none fitted)
    fitness: float                 # share of the patch within the last ICP distance of the cloud
    rmse: float
    score: float                   # share of the patch within `score_distance` of the cloud, after ICP
    shift_m: float                 # how far the query origin moved
    rotation_deg: float
    reason: str = ""

    def to_dict(self) -> dict:
        return {"accepted": self.accepted, "demo": self.demo, "fitness": self.fitness, "rmse": self.rmse,
                "score": self.score, "shift_m": self.shift_m, "rotation_deg": self.rotation_deg,
                "reason": self.reason}


def _check(s: LocalRegistrationSettings) -> None:
    if s.estimation not in ("point_to_plane", "point_to_point"):
        raise RndfError(f"local_registration.estimation must be point_to_plane or point_to_point, not '{s.estimation}'")
    if s.dof not in ("translation", "rigid"):
        raise RndfError(f"local_registration.dof must be translation or rigid, not '{s.dof}'")
    if s.choose not in ("best", "mean"):
        raise RndfError(f"local_registration.choose must be best or mean, not '{s.choose}'")
    unknown = sorted(set(s.roles) - set(ROLES))
    if unknown or not s.roles:
        raise RndfError(f"local_registration.roles must name parent and/or child, not {list(s.roles)}")


def _target(cloud: np.ndarray, pose: np.ndarray, patches: Sequence[np.ndarray], s: LocalRegistrationSettings):
    """The observed points a patch placed at `pose` can reach (its radius, the largest accepted
    shift and correspondence distance), downsampled, and their k-d tree; None when fewer than 20."""
    from scipy.spatial import cKDTree

    cloud = np.asarray(cloud, float)
    if cloud.ndim != 2 or cloud.shape[1] != 3 or len(cloud) < 20 or not np.isfinite(cloud).all():
        raise RndfError(f"local registration needs a finite (N, 3) cloud of at least 20 points, got shape "
                        f"{cloud.shape}")
    reach = max(float(np.linalg.norm(p, axis=1).max()) for p in patches if len(p)) + s.max_shift + max(s.distances)
    near = cloud[np.linalg.norm(cloud - pose[:3, 3], axis=1) <= reach]
    if len(near) < 20:
        return None
    near = _downsample(near, s.voxel)
    return near, cKDTree(near)


def _translation_icp(sources: Sequence[np.ndarray], target, s: LocalRegistrationSettings) -> list[np.ndarray]:
    """Per source, the translation minimising the squared distances to the nearest target points
    within each correspondence distance in turn (the mean of the residuals, iterated). All sources
    move in one k-d tree query per iteration; each stops on its own (a step below `tolerance`, or
    no point within the distance), as if registered alone."""
    points, tree = target
    sizes = [len(src) for src in sources]
    owner = np.repeat(np.arange(len(sources)), sizes)
    stacked = np.concatenate(sources) if sources else np.zeros((0, 3))
    t = np.zeros((len(sources), 3))
    for dist in s.distances:
        active = np.ones(len(sources), bool)
        for _ in range(int(s.iterations)):
            live = active[owner]
            if not live.any():
                break
            who, moved = owner[live], stacked[live] + t[owner[live]]
            d, idx = tree.query(moved, distance_upper_bound=float(dist))
            hit = np.isfinite(d)
            count = np.bincount(who[hit], minlength=len(sources))
            residual = points[idx[hit]] - moved[hit]
            sums = np.stack([np.bincount(who[hit], residual[:, j], minlength=len(sources)) for j in range(3)], 1)
            stepping = active & (count > 0)
            step = sums[stepping] / count[stepping, None]
            t[stepping] += step
            active[~stepping] = False
            active[np.flatnonzero(stepping)[np.linalg.norm(step, axis=1) < s.tolerance]] = False
    out = []
    for ti in t:
        D = np.eye(4)
        D[:3, 3] = ti
        out.append(D)
    return out


def _rigid_icp(src: np.ndarray, target, s: LocalRegistrationSettings) -> np.ndarray:
    import open3d as o3d

    reg = o3d.pipelines.registration
    points, _ = target
    source = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(src))
    tgt = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    if s.estimation == "point_to_plane":
        tgt.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=4 * s.voxel, max_nn=30))
        estimation = reg.TransformationEstimationPointToPlane()
    else:
        estimation = reg.TransformationEstimationPointToPoint(False)
    D = np.eye(4)
    for dist in s.distances:
        D = np.asarray(reg.registration_icp(source, tgt, float(dist), D, estimation,
                                            reg.ICPConvergenceCriteria(max_iteration=int(s.iterations))).transformation)
    return D


def _register(pose: np.ndarray, patches: Sequence[np.ndarray], target, ks: Sequence[int],
              s: LocalRegistrationSettings) -> list[FrameRefinement]:
    """Each patch (demo `ks[i]`) placed by `pose` registered onto `target`, coarse to fine;
    accepted within the limits."""
    sources = [transform_points(pose, patch) for patch in patches]
    if s.dof == "translation":
        moves = _translation_icp(sources, target, s)
    else:
        moves = [_rigid_icp(src, target, s) for src in sources]
    moved = [transform_points(D, src) for D, src in zip(moves, sources)]
    distances = np.split(target[1].query(np.concatenate(moved))[0], np.cumsum([len(m) for m in moved])[:-1])
    return [_judge(pose, D, d, k, s) for D, d, k in zip(moves, distances, ks)]


def _judge(pose: np.ndarray, D: np.ndarray, d: np.ndarray, k: int, s: LocalRegistrationSettings) -> FrameRefinement:
    inlier = d <= s.distances[-1]
    fitness = float(inlier.mean())
    rmse = float(np.sqrt(np.mean(d[inlier] ** 2))) if inlier.any() else 0.0
    score = float(np.mean(d <= s.score_distance))
    refined = D @ pose
    shift = float(np.linalg.norm(refined[:3, 3] - pose[:3, 3]))
    rot = _rotation_deg(refined[:3, :3] @ pose[:3, :3].T)
    if fitness < s.min_fitness:
        return FrameRefinement(pose, False, k, fitness, rmse, score, shift, rot, f"fits {fitness:.2f} < min_fitness")
    if shift > s.max_shift or rot > s.max_rotation_deg:
        return FrameRefinement(pose, False, k, fitness, rmse, score, shift, rot,
                               f"moved {100 * shift:.1f} cm / {rot:.0f} deg, beyond the limits")
    return FrameRefinement(refined, True, k, fitness, rmse, score, shift, rot)


def _rotation_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))


def _mean_pose(poses: Sequence[np.ndarray]) -> np.ndarray:
    """Translation mean and the chordal mean of the rotations (projected back onto SO(3))."""
    U, _, Vt = np.linalg.svd(np.mean([p[:3, :3] for p in poses], axis=0))
    if np.linalg.det(U @ Vt) < 0:
        U[:, -1] *= -1
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = U @ Vt, np.mean([p[:3, 3] for p in poses], axis=0)
    return out


def refine_frame(pose: np.ndarray, cloud: np.ndarray, patches: Sequence[np.ndarray],
                 s: LocalRegistrationSettings | None = None) -> FrameRefinement:
    """One query pose `pose` (4x4, query frame -> world) refined by registering each demo patch,
    placed by it, onto the observed `cloud` (N, 3); the accepted patch of the highest score is
    taken (`choose` does not apply: see `refine_relation`)."""
    s = s or LocalRegistrationSettings()
    _check(s)
    pose = np.asarray(pose, float)
    if not any(len(p) for p in patches):
        raise RndfError("local registration needs at least one demo patch")
    target = _target(cloud, pose, patches, s)
    if target is None:
        return FrameRefinement(pose, False, None, 0.0, 0.0, 0.0, 0.0, 0.0, "no observed points near the frame")
    ks = [k for k, p in enumerate(patches) if len(p)]
    fits = _register(pose, [patches[k] for k in ks], target, ks, s)
    good = [f for f in fits if f.accepted]
    if not good:
        return FrameRefinement(pose, False, None, max(f.fitness for f in fits), 0.0, 0.0, 0.0, 0.0,
                               "no patch fits within the limits: " + "; ".join(sorted({f.reason for f in fits})))
    return max(good, key=lambda f: (f.score, -f.rmse))


def refine_relation(parent_pose: np.ndarray, child_pose: np.ndarray, parent_points: np.ndarray,
                    child_points: np.ndarray, patches: DemoPatches, s: LocalRegistrationSettings | None = None
                    ) -> tuple[np.ndarray, dict[str, np.ndarray], dict]:
    """T_B from the two localised query poses, their frames registered demo by demo.

    For demo k, its parent patch registered onto the parent cloud gives the map A_k from demo k's
    scene to the test parent, its child patch the map C_k to the test child, and the demo's own
    relation carried over is T_B,k = A_k C_k^-1: the demo's query pose cancels, so the targets'
    alignment error between demos does not enter (a frame refined alone by another demo's patch
    would carry it). The demo whose registrations score best (the product over the roles) is
    taken, or with `choose=mean` the mean of T_B,k over the demos registered within the limits.
    With one role in `s.roles` only that frame is registered. Returns T_B, the two query poses
    after it (the chosen demo's; for the mean, the means) and what the registration did."""
    s = s or LocalRegistrationSettings()
    _check(s)
    given = {"parent": np.asarray(parent_pose, float), "child": np.asarray(child_pose, float)}
    clouds = {"parent": parent_points, "child": child_points}
    T_B = given["parent"] @ np.linalg.inv(given["child"])
    demos = [k for k in range(len(patches.parent)) if all(len(patches.of(r)[k]) for r in s.roles)]
    if not demos:
        raise RndfError(f"demo patches of {patches.task}: no demo has a patch for {', '.join(s.roles)}")
    targets = {r: _target(clouds[r], given[r], [patches.of(r)[k] for k in demos], s) for r in s.roles}
    if any(t is None for t in targets.values()):
        return T_B, given, {"accepted": False, "reason": "no observed points near a frame", "demos_fitted": 0}
    by_role = {r: _register(given[r], [patches.of(r)[k] for k in demos], targets[r], demos, s) for r in s.roles}
    fits = {k: {r: by_role[r][i] for r in s.roles} for i, k in enumerate(demos)}
    good = [k for k in demos if all(f.accepted for f in fits[k].values())]
    if not good:
        reasons = sorted({f.reason for k in demos for f in fits[k].values() if not f.accepted})
        return T_B, given, {"accepted": False, "reason": "no demo registers within the limits: " + "; ".join(reasons),
                            "demos_fitted": 0}
    poses_of = lambda k: {r: fits[k][r].pose if r in fits[k] else given[r] for r in ROLES}  # noqa: E731
    if s.choose == "best":
        k = max(good, key=lambda k: (float(np.prod([f.score for f in fits[k].values()])),
                                     -sum(f.rmse for f in fits[k].values())))
        poses, chosen = poses_of(k), k
        T_B = poses["parent"] @ np.linalg.inv(poses["child"])
    else:
        each = [poses_of(k) for k in good]
        T_B = _mean_pose([p["parent"] @ np.linalg.inv(p["child"]) for p in each])
        poses, chosen = {r: _mean_pose([p[r] for p in each]) for r in ROLES}, None
    info = {"accepted": True, "demo": chosen, "demos_fitted": len(good)}
    for r in s.roles:
        f = fits[chosen][r] if chosen is not None else None
        info[r] = {"shift_m": float(np.linalg.norm(poses[r][:3, 3] - given[r][:3, 3])),
                   "rotation_deg": _rotation_deg(poses[r][:3, :3] @ given[r][:3, :3].T),
                   **({"fitness": f.fitness, "rmse": f.rmse, "score": f.score} if f is not None else {})}
    return T_B, poses, info
