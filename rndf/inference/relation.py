"""Relational inference (main paper Eq. 5-6) and the target descriptors it matches (spec A6).

A query set X (zero mean) placed at the interaction point x_AB of a demonstration gives two
target descriptors: Z_A w.r.t. the parent's cloud and Z_B w.r.t. the child's cloud in its final,
placed configuration. On a new scene, localising X on the parent gives T_XA (where the child's
interaction region must go); localising X on the child gives T_XB (where that region is now);
the child is moved by T_B = T_XA T_XB^-1.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from rndf.errors import RndfError
from rndf.geometry import make_pose, transform_points
from rndf.inference.localize import LocalizationResult, MatchTerm, SurfaceTerm, localize_frame
from rndf.models.ndf import NDF
from rndf.settings import CandidateSettings, LocalizeSettings

TARGETS_FORMAT = "rndf-targets/1"
OPTIONAL_ARRAYS = ("distance_parent", "distance_child", "frame_query_parent", "frame_query_child")
# the group eval/localize of pipelines.evaluate: `LocalizeSettings.preset(<name>)` reads <name>.yaml
LOCALIZE_PRESETS = Path(__file__).resolve().parents[2] / "conf" / "eval" / "localize"


@dataclass
class RelationTargets:
    task: str
    parent_category: str
    child_category: str
    query: np.ndarray              # (M, 3) zero mean
    target_parent: np.ndarray      # (M, D_A)
    target_child: np.ndarray       # (M, D_B)
    meta: dict = field(default_factory=dict)
    # (M,) metres: each query point's distance to the nearest point of the demos' parent / child
    # cloud at the aligned poses, averaged over demos (None in targets built before they existed)
    distance_parent: np.ndarray | None = None
    distance_child: np.ndarray | None = None
    # (n_demos, 4, 4): the query set's pose on each demo in the object frame the parent's / child's
    # NDF predicts there (`localize.predicted_frame`): initial poses on a new cloud (None: targets
    # built before them, or NDFs without a frame head)
    frame_query_parent: np.ndarray | None = None
    frame_query_child: np.ndarray | None = None

    def save(self, path: str | Path) -> None:
        payload = {"format": TARGETS_FORMAT, "task": self.task, "parent_category": self.parent_category,
                   "child_category": self.child_category,
                   "query": torch.as_tensor(self.query, dtype=torch.float32),
                   "target_parent": torch.as_tensor(self.target_parent, dtype=torch.float32),
                   "target_child": torch.as_tensor(self.target_child, dtype=torch.float32),
                   "meta": self.meta}
        for key in OPTIONAL_ARRAYS:
            if getattr(self, key) is not None:
                payload[key] = torch.as_tensor(getattr(self, key), dtype=torch.float32)
        from rndf.models.checkpoint import save_payload

        save_payload(path, payload)

    @classmethod
    def load(cls, path: str | Path, task: str | None = None) -> "RelationTargets":
        from rndf.models.checkpoint import read_task_payload

        p = read_task_payload(path, TARGETS_FORMAT, "targets",
                              "build them (python -m pipelines.build_targets task=<task>)", task)
        distances = {k: p[k].double().numpy() for k in OPTIONAL_ARRAYS if k in p}
        return cls(p["task"], p["parent_category"], p["child_category"], p["query"].double().numpy(),
                   p["target_parent"].double().numpy(), p["target_child"].double().numpy(), p["meta"],
                   **distances)

    def query_up(self) -> np.ndarray:
        """World up in the query set's frame, where the demos had it (their parents rest on the
        table): the mean over the demos' query poses of R^T z, normalised."""
        poses = self.meta.get("demo_query_poses")
        if not poses:
            raise RndfError(f"targets of {self.task} record no demo query poses; rebuild them "
                            "(python -m pipelines.build_targets)")
        up = np.sum([np.asarray(p, float)[:3, :3].T[:, 2] for p in poses.values()], axis=0)
        return up / np.linalg.norm(up)

    def check_models(self, parent_ndf: NDF, child_ndf: NDF) -> None:
        for role, ndf, cat, tgt in (("parent", parent_ndf, self.parent_category, self.target_parent),
                                    ("child", child_ndf, self.child_category, self.target_child)):
            if ndf.category != cat:
                raise RndfError(f"targets of {self.task} need a {cat} NDF as {role}, got a "
                                f"{ndf.category} NDF")
            if tgt.shape[1] != ndf.descriptor_dim:
                raise RndfError(f"targets of {self.task}: {role} descriptors have {tgt.shape[1]} "
                                f"dimensions, the {cat} NDF gives {ndf.descriptor_dim}; rebuild "
                                "the targets with this checkpoint")
            # descriptors of another checkpoint of the same size would match nothing, silently
            built_with = self.meta.get(f"{role}_checkpoint_sha256")
            loaded = getattr(ndf, "metadata", {}).get("checkpoint_sha256")
            if built_with and loaded and built_with != loaded:
                source = next((p for p, h in self.meta.get("inputs", {}).items() if h == built_with), "another file")
                path = ndf.metadata.get("checkpoint_path", "this checkpoint")
                raise RndfError(f"targets of {self.task} were built with {source} as the {cat} NDF (sha256 "
                                f"{built_with[:12]}), not {path} ({loaded[:12]}): use that file, or build targets "
                                f"for this one (python -m pipelines.build_targets task={self.task} "
                                f"{role}_checkpoint={path} out_path=<a new file>)")


def _subsample(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    points = np.asarray(points, dtype=np.float64)
    if len(points) == 0:
        raise RndfError("empty point cloud: the object is out of view or not segmented")
    if len(points) <= n:
        return points
    return points[rng.choice(len(points), n, replace=False)]


def cloud_distances(points: np.ndarray, query_world: np.ndarray) -> np.ndarray:
    """(M,) distance from each query point to the nearest point of the cloud (N, 3)."""
    from scipy.spatial import cKDTree

    return cKDTree(np.asarray(points, float)).query(np.asarray(query_world, float))[0]


def descriptors_at(ndf: NDF, points: np.ndarray, query_world: np.ndarray) -> np.ndarray:
    dtype, device = next(ndf.parameters()).dtype, next(ndf.parameters()).device
    with torch.no_grad():
        d = ndf.descriptors(torch.as_tensor(points, dtype=dtype, device=device)[None],
                            torch.as_tensor(query_world, dtype=dtype, device=device)[None])[0]
    return d.double().cpu().numpy()


def localize(ndf: NDF, points: np.ndarray, query: np.ndarray, target: np.ndarray,
             s: LocalizeSettings, seed: int, callback=None, also: Sequence[MatchTerm] = (),
             distance: np.ndarray | None = None, frames: np.ndarray | None = None, flips: bool = False,
             prior=None, spins: Sequence[float] = ()) -> LocalizationResult:
    """`localize_frame` with the settings `s` on a subsampled cloud. `distance` (M,): the query
    points' target distances to the cloud, used when `s.surface_weight` > 0. `frames` (k, 4, 4):
    the query set's poses in the predicted object frame (`RelationTargets.frame_query_*`), the
    first `s.frame_inits` of them initial poses; with `flips`, each of them turned by each of
    `s.turns_deg` about its x and its y axis too (two more inits per turn). `prior((n, 3, 3)
    rotations) -> (n,)`: costs added to the inits' final losses to pick the result (None: the
    lowest loss), kept as `init_scores`. `spins` (degrees): each frame init also
    turned by each of these about the predicted object frame's up axis (before the flips)."""
    rng = np.random.default_rng(seed)
    also = [MatchTerm(m.ndf, _subsample(m.points, s.n_points, rng), m.target, m.weight) for m in also]
    points = _subsample(points, s.n_points, rng)
    if s.surface_weight > 0:
        if distance is None:
            raise RndfError("localize.surface_weight > 0 needs the targets' query distances; these targets "
                            "predate them: rebuild them (python -m pipelines.build_targets task=<task>)")
        also = [*also, SurfaceTerm(points, distance, s.surface_weight, s.surface_clip)]
    frame_inits = None
    if s.frame_inits > 0:
        if frames is None:
            raise RndfError("localize.frame_inits > 0 needs the targets' query frames and these targets have none: "
                            "add them (python -m pipelines.build_targets task=<task> attach_only=true), or, for NDFs "
                            "without a frame head, localise from random inits (eval/localize=random)")
        frame_inits = np.asarray(frames, float)[:s.frame_inits]
    n_inits = s.n_inits
    if len(spins) and frame_inits is not None:
        n_frame = len(frame_inits)
        frame_inits = np.concatenate([make_pose(Rotation.from_euler("z", a, degrees=True).as_matrix(), np.zeros(3))
                                      @ frame_inits for a in (0.0, *spins)])
        n_inits += len(frame_inits) - n_frame
    if flips and frame_inits is not None:
        before = len(frame_inits)
        turns = [np.zeros(3)] + [np.deg2rad(a) * np.asarray(axis, float) for a in s.turns_deg
                                 for axis in ([1, 0, 0], [0, 1, 0])]
        frame_inits = np.concatenate([frame_inits @ make_pose(Rotation.from_rotvec(r).as_matrix(), np.zeros(3))
                                      for r in turns])
        n_inits += len(frame_inits) - before
    res = _localize(ndf, points, query, target, s, n_inits, rng, callback, also, frame_inits)
    if prior is not None:
        res.init_scores = np.asarray(res.init_losses, float) + np.asarray(prior(res.init_poses[:, :3, :3]), float)
        best = int(np.argmin(res.init_scores))
        res.pose, res.loss, res.best_init = res.init_poses[best], float(res.init_losses[best]), best
    return res


def distinct_minima(res: LocalizationResult, k: int, min_distance: float, min_angle_deg: float) -> list[int]:
    """The inits of the `k` best distinct minima of a localisation, best first (by its `scores`):
    an init is a new minimum when its query origin lies at least
    `min_distance` (metres) from, or its query frame turns by at least `min_angle_deg` against,
    every better one kept."""
    keep: list[int] = []
    for i in np.argsort(res.scores, kind="stable"):
        P = res.init_poses[i]
        if all(np.linalg.norm(P[:3, 3] - res.init_poses[j][:3, 3]) >= min_distance
               or Rotation.from_matrix(P[:3, :3].T @ res.init_poses[j][:3, :3]).magnitude()
               >= np.deg2rad(min_angle_deg) for j in keep):
            keep.append(int(i))
            if len(keep) == k:
                break
    return keep


def _localize(ndf, points, query, target, s: LocalizeSettings, n_inits: int, rng, callback, also,
              frame_inits) -> LocalizationResult:
    max_offset = None
    if s.reach is not None:
        # the cloud's radius about its centroid, robust to a few stray points of the segmentation
        radius = float(np.quantile(np.linalg.norm(points - points.mean(0), axis=1), 0.98))
        max_offset = s.reach * radius
    if s.n_query is not None and s.n_query < len(query):
        # a random subset of the query set with its target descriptors: the cost of an iteration
        # is linear in the number of queries; the set stays zero-mean up to the subset's offset,
        # which the pose absorbs, so the returned pose is that of the whole (zero-mean) set
        keep = rng.choice(len(query), s.n_query, replace=False)
        offset = query[keep].mean(0)
        also = [MatchTerm(m.ndf, m.points, np.asarray(m.target)[keep], m.weight) if isinstance(m, MatchTerm)
                else SurfaceTerm(m.points, np.asarray(m.target)[keep], m.weight, m.clip) for m in also]
        if frame_inits is not None:
            frame_inits = frame_inits @ make_pose(None, offset)     # the subset's own (centred) frame
        res = localize_frame(ndf, points, query[keep], target[keep],
                             n_inits=n_inits, n_iters=s.n_iters, lr=s.lr, seed=int(rng.integers(1 << 30)),
                             callback=callback, also=also, max_offset=max_offset,
                             prune_after=s.prune_after, prune_keep=s.prune_keep, lr_final=s.lr_final,
                             frame_inits=frame_inits)
        return _shift_query_origin(res, offset)
    return localize_frame(ndf, points, query, target, n_inits=n_inits,
                          n_iters=s.n_iters, lr=s.lr, seed=int(rng.integers(1 << 30)), callback=callback,
                          also=also, max_offset=max_offset, prune_after=s.prune_after, prune_keep=s.prune_keep,
                          lr_final=s.lr_final, frame_inits=frame_inits)


def _shift_query_origin(res: LocalizationResult, offset: np.ndarray) -> LocalizationResult:
    """`localize_frame` centres its query set; a subset centred at `offset` (in the whole set's
    frame) localised at pose T puts the whole set at T @ translate(-offset)."""
    shift = make_pose(None, -np.asarray(offset, float))
    res.pose = res.pose @ shift
    res.init_poses = res.init_poses @ shift
    return res


def _query_and_clouds(demos: Sequence, n_query: int, query_std: float, n_points: int, seed: int,
                      clouds_from: str) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
    """The query set and each demo's subsampled (parent, child) clouds, drawn from `seed`."""
    rng = np.random.default_rng(seed)
    query = rng.normal(size=(n_query, 3)) * query_std
    query -= query.mean(0)
    clouds = [(_subsample(p, n_points, rng), _subsample(c, n_points, rng))
              for p, c in (d.placed_clouds(clouds_from) for d in demos)]
    return query, clouds


def _query_distances(query: np.ndarray, clouds, poses: dict) -> tuple[np.ndarray, np.ndarray]:
    """Mean over the demos with a query pose of each query point's distance to their clouds."""
    placed = {k: transform_points(pose, query) for k, pose in poses.items()}
    return tuple(np.mean([cloud_distances(clouds[k][j], x) for k, x in sorted(placed.items())], axis=0)
                 for j in (0, 1))


def _query_frames(parent_ndf: NDF, child_ndf: NDF, clouds, poses: dict
                  ) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(frame_query_parent, frame_query_child): each demo's query pose (in demo order) in the
    object frame each NDF predicts on that demo's cloud; None for an NDF without a frame head."""
    from rndf.inference.localize import predicted_frame

    out = []
    for j, ndf in enumerate((parent_ndf, child_ndf)):
        if ndf.frame_head is None:
            out.append(None)
            continue
        dtype, device = next(ndf.parameters()).dtype, next(ndf.parameters()).device
        frames = []
        for k, pose in sorted(poses.items()):
            with torch.no_grad():
                enc = ndf.encode(torch.as_tensor(clouds[k][j], dtype=dtype, device=device)[None])
            frames.append(np.linalg.inv(predicted_frame(ndf, enc)) @ pose)
        out.append(np.stack(frames))
    return out[0], out[1]


def _redrawn(targets: RelationTargets, demos: Sequence, n_points: int):
    """(query, clouds, poses) of `build_targets` again, from the seed in `targets.meta`."""
    m = targets.meta
    if len(demos) != m["n_demos"]:
        raise RndfError(f"targets of {targets.task} were built from {m['n_demos']} demos, not {len(demos)}")
    query, clouds = _query_and_clouds(demos, len(targets.query), float(m["query_std"]), n_points,
                                      int(m["seed"]), m.get("clouds_from", "final"))
    if not np.allclose(query, targets.query, atol=1e-6):
        raise RndfError(f"targets of {targets.task}: the query set drawn from their seed differs from the "
                        "stored one; rebuild them (python -m pipelines.build_targets)")
    poses = {int(k): np.asarray(v, float) for k, v in m["demo_query_poses"].items()}
    return query, clouds, poses


def attach_query_distances(targets: RelationTargets, demos: Sequence, n_points: int) -> RelationTargets:
    """Give targets built before `distance_parent` / `distance_child` existed their distances,
    without re-running the alignment: the query set and the subsampled demo clouds are drawn
    again from the seed in `targets.meta` (checked against the stored query set), and placed
    at the demo query poses the alignment found. `n_points` is the build's
    `localize.n_points`. The result equals what a fresh `build_targets` computes."""
    query, clouds, poses = _redrawn(targets, demos, n_points)
    targets.distance_parent, targets.distance_child = _query_distances(query, clouds, poses)
    return targets


def attach_query_frames(targets: RelationTargets, demos: Sequence, parent_ndf: NDF, child_ndf: NDF,
                        n_points: int) -> RelationTargets:
    """Give targets built before `frame_query_parent` / `frame_query_child` existed their
    frames, as `attach_query_distances` does the distances (the same as a fresh build)."""
    targets.check_models(parent_ndf, child_ndf)
    _, clouds, poses = _redrawn(targets, demos, n_points)
    targets.frame_query_parent, targets.frame_query_child = _query_frames(parent_ndf, child_ndf, clouds, poses)
    return targets


def build_targets(task: str, parent_ndf: NDF, child_ndf: NDF, demos: Sequence, n_query: int = 500,
                  query_std: float = 0.02, rounds: int = 3, settings: LocalizeSettings | None = None,
                  seed: int = 0, recorder=None, keypoints: Sequence[np.ndarray] | None = None,
                  align_on: str = "parent", clouds_from: str = "final") -> RelationTargets:
    """Target descriptors from demonstrations, aligned across them by alternating minimisation.

    The demo carrying the keypoint x_AB gives the reference query pose (X translated to x_AB).
    Each round localises X on every demo's parent cloud against the current mean target and
    re-averages both objects' descriptors at the found poses (`rounds` = Q; 0 uses the labelled
    demo alone). `recorder` (`rndf.recording.rerun_targets.TargetsRecorder`) records the demos
    and the query set's pose on each in each round.

    `keypoints` (one x_AB per demo) replaces the alignment (the ablation "several demos without
    alignment"): the query set sits at each demo's own keypoint, unrotated, and the descriptors
    there are averaged; `rounds` must then be 0.

    `align_on`: `parent` localises X on each demo's parent cloud alone (spec A6); `both` matches
    the parent's and the child's current targets at once (the child is placed in the demo, so
    the same pose of X must fit both objects). The child's descriptors then agree across demos
    too, where `parent` alone leaves them blurred by each demo's parent localisation error.

    `clouds_from` (`final` | `start`) picks each demo's clouds, see `Demo.placed_clouds`."""
    if align_on not in ("parent", "both"):
        raise RndfError(f"align_on must be parent or both, not '{align_on}'")
    s = settings or LocalizeSettings()
    labelled = [d for d in demos if d.keypoint is not None]
    if not labelled:
        raise RndfError(f"{task}: no demonstration carries the keypoint x_AB")
    query, clouds = _query_and_clouds(demos, n_query, query_std, s.n_points, seed, clouds_from)

    def both_at(k: int, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        world = transform_points(pose, query)
        return descriptors_at(parent_ndf, clouds[k][0], world), descriptors_at(child_ndf, clouds[k][1], world)

    ref = demos.index(labelled[0])
    ref_pose = make_pose(None, labelled[0].keypoint)
    z_a, z_b = both_at(ref, ref_pose)
    poses = {ref: ref_pose}
    if keypoints is not None:
        if rounds:
            raise RndfError("per-demo keypoints replace the alignment: use rounds=0 with them")
        if len(keypoints) != len(demos):
            raise RndfError(f"{len(keypoints)} keypoints for {len(demos)} demos")
        poses = {k: make_pose(None, np.asarray(kp, float)) for k, kp in enumerate(keypoints)}
        both = [both_at(k, poses[k]) for k in range(len(demos))]
        z_a, z_b = np.mean([a for a, _ in both], axis=0), np.mean([b for _, b in both], axis=0)
    if recorder is not None:
        for k, d in enumerate(demos):
            recorder.demo(k, clouds[k][0], clouds[k][1], d.keypoint)
        recorder.query_on(0, ref, transform_points(ref_pose, query), None)
    losses: list[list[float]] = []
    for q in range(rounds):
        za_all, zb_all, round_losses = [], [], []
        for k in range(len(demos)):
            also = [MatchTerm(child_ndf, clouds[k][1], z_b)] if align_on == "both" else []
            res = localize(parent_ndf, clouds[k][0], query, z_a, s, seed=seed * 1000 + q * 100 + k, also=also)
            poses[k] = res.pose
            round_losses.append(res.loss)
            if recorder is not None:
                recorder.query_on(q + 1, k, transform_points(res.pose, query), res.loss)
            a, b = both_at(k, res.pose)
            za_all.append(a)
            zb_all.append(b)
        z_a, z_b = np.mean(za_all, axis=0), np.mean(zb_all, axis=0)
        losses.append(round_losses)
    d_a, d_b = _query_distances(query, clouds, poses)
    f_a, f_b = _query_frames(parent_ndf, child_ndf, clouds, poses)
    meta = {"n_demos": len(demos), "rounds": rounds, "query_std": query_std, "seed": seed,
            "alignment": "keypoints" if keypoints is not None else ("rounds" if rounds else "labelled demo"),
            "align_on": align_on, "clouds_from": clouds_from,
            "demo_query_poses": {str(k): v.tolist() for k, v in sorted(poses.items())},
            "alignment_losses": losses,
            "demos": [f"{d.task}/{d.index}:{d.parent_id}+{d.child_id}" for d in demos]}
    return RelationTargets(task, parent_ndf.category, child_ndf.category, query, z_a, z_b, meta, d_a, d_b, f_a, f_b)


@dataclass
class RelationResult:
    T_B: np.ndarray                 # 4x4 world transform to apply to the child
    parent_frame: LocalizationResult
    child_frame: LocalizationResult
    seconds: float = 0.0
    # the parent localisation's inits of its best distinct minima, best first (`CandidateSettings`)
    candidates: list[int] = field(default_factory=list)

    def candidate_T_B(self) -> list[np.ndarray]:
        """T_B of each candidate, best first: the child's localisation against each parent minimum."""
        child = np.linalg.inv(self.child_frame.pose)
        return [self.parent_frame.init_poses[i] @ child for i in self.candidates]


def infer_relation(parent_ndf: NDF, child_ndf: NDF, targets: RelationTargets, parent_points,
                   child_points, settings: LocalizeSettings | None = None, seed: int = 0,
                   recorder=None, support_z: float | None = None,
                   candidates: CandidateSettings | None = None) -> RelationResult:
    """T_B (4x4) that moves the child so that it relates to the parent as in the demonstrations.

    `recorder` (a `rndf.recording.TrialRecorder`) records both optimisations. `support_z`: the
    height of the plane objects rest on (a table top, world z up); a parent cloud that reaches it
    (`settings.support_gap`) rests there, and `settings.up_weight` then prefers the parent frames
    whose up is the demos' (`RelationTargets.query_up`). `candidates`: the parent's localisation
    also from its frame inits spun about the predicted up axis, and its `k` best distinct minima
    kept (`RelationResult.candidates`; None: the best alone)."""
    import time

    t0 = time.perf_counter()
    s = settings or LocalizeSettings()
    targets.check_models(parent_ndf, child_ndf)
    parent_points = np.asarray(parent_points)
    cb = (lambda role: recorder.localization_callback(role, s.n_iters)) if recorder else (lambda role: None)
    prior = None
    if s.up_weight > 0 and support_z is not None and parent_rests(parent_points, support_z, s.support_gap):
        up = targets.query_up()
        prior = lambda R: s.up_weight * 0.5 * (1.0 - (R @ up)[:, 2])     # noqa: E731
    on_parent = localize(parent_ndf, parent_points, targets.query, targets.target_parent, s,
                         seed=2 * seed, callback=cb("parent"), distance=targets.distance_parent,
                         frames=targets.frame_query_parent, flips="parent" in s.flip_roles, prior=prior,
                         spins=candidates.spin_deg if candidates is not None else ())
    on_child = localize(child_ndf, np.asarray(child_points), targets.query, targets.target_child, s,
                        seed=2 * seed + 1, callback=cb("child"), distance=targets.distance_child,
                        frames=targets.frame_query_child, flips="child" in s.flip_roles)
    if recorder is not None:
        recorder.localized("parent", on_parent, targets.query)
        recorder.localized("child", on_child, targets.query)
    T_B = on_parent.pose @ np.linalg.inv(on_child.pose)
    kept = ([on_parent.best_init] if candidates is None or candidates.k <= 1 else
            distinct_minima(on_parent, candidates.k, candidates.min_distance, candidates.min_angle_deg))
    return RelationResult(T_B, on_parent, on_child, time.perf_counter() - t0, kept)


def parent_rests(points: np.ndarray, support_z: float, gap: float) -> bool:
    """Whether a cloud reaches within `gap` of the support plane at height `support_z` (its lowest
    points, robust to a few stray ones): the object rests on it rather than being held in the air."""
    return bool(np.quantile(np.asarray(points, float)[:, 2], 0.005) - support_z < gap)


def evaluation_settings(targets: RelationTargets) -> LocalizeSettings:
    """The localisation `pipelines.evaluate` runs at its defaults (the preset `frames`), less what
    `targets` cannot give: no surface term without their query distances, and without their
    query frames (NDFs without a frame head) the random-init schedule, the preset `random`."""
    frames = targets.frame_query_parent is not None and targets.frame_query_child is not None
    s = LocalizeSettings.preset("frames" if frames else "random")
    if targets.distance_parent is None or targets.distance_child is None:
        s.surface_weight = 0.0
    return s


@dataclass
class RelationRun:
    """What each step of the chain localise -> register -> refine -> clear did (a step not run: None)."""
    T_B: np.ndarray                              # the child's motion after the last step run
    T_B_localised: np.ndarray                    # from the two localisations (or the ones given)
    frames: dict                                 # role -> localised query pose (4x4)
    localisation: RelationResult | None = None   # None when the localisations were given
    T_B_registered: np.ndarray | None = None
    registered_frames: dict | None = None        # role -> query pose after the registration
    registration: dict | None = None             # what the registration did (rndf.inference.local_registration)
    registration_seconds: float = 0.0
    T_B_refined: np.ndarray | None = None
    refinement: object | None = None             # rndf.inference.refine.RefineResult
    refine_seconds: float = 0.0
    clearance: object | None = None              # rndf.inference.clearance.OverlapResult
    # the localisation's candidates, best first (the first is this run's): T_B, the parent's query
    # pose and the score that ranked it (Relation's `candidates` settings; one without them)
    candidates: list[dict] = field(default_factory=list)

    @property
    def T_B_unrefined(self) -> np.ndarray:
        """The pose before the energy's refinement (the registered one where registered)."""
        return self.T_B_localised if self.T_B_registered is None else self.T_B_registered


class Relation:
    """A task's two NDFs and targets, ready for `infer_relation(parent_points, child_points)`.

        rel = Relation.load("mug_on_rack")            # models/ndf_<cat>.ckpt, models/targets_<task>.pt
        T_B = rel.infer_relation(rack_cloud, mug_cloud)   # (N, 3) world clouds -> 4x4

    The chain is the one `pipelines.evaluate` runs for R-NDF and R-NDF + EBM: both localisations,
    the local registration of the query frames (with the demos' patches), the energy's refinement
    (with a `refiner`, `rndf.inference.refine.EnergyRefiner`) and, given the depth views, the
    clearance step (the evaluation applies that step to every method, as its final placement).
    """

    def __init__(self, parent_ndf: NDF, child_ndf: NDF, targets: RelationTargets,
                 settings: LocalizeSettings | None = None, clearance=None, patches=None, registration=None,
                 refiner=None, candidates: CandidateSettings | None = None):
        targets.check_models(parent_ndf, child_ndf)
        self.clearance = clearance     # `rndf.inference.clearance.ClearanceSettings` (None: its defaults)
        # `rndf.inference.local_registration.DemoPatches` of the task: with them the localised frames are
        # registered (`registration`: its `LocalRegistrationSettings`, None: the defaults)
        if patches is not None and patches.task != targets.task:
            raise RndfError(f"demo patches of {patches.task} cannot refine the relation of {targets.task}")
        self.patches, self.registration, self.refiner = patches, registration, refiner
        self.parent_ndf, self.child_ndf, self.targets = parent_ndf, child_ndf, targets
        self.settings = settings or evaluation_settings(targets)
        self.candidates = candidates   # several placements (None: the best localisation alone)
        self.last: RelationRun | None = None

    @classmethod
    def load(cls, task: str, models_dir: str | Path = "models", settings: LocalizeSettings | None = None,
             registration: bool | None = None) -> "Relation":
        """The release files of `task` in `models_dir`; with `registration` (None: as the task's
        config says, `local_registration`), its demo patches (`patches_<task>.pt`) too, when
        they are there."""
        from rndf.inference.local_registration import DemoPatches
        from rndf.models import load_ndf
        from rndf.tasks import load_task

        if registration is None:
            registration = load_task(task).local_registration

        targets = RelationTargets.load(Path(models_dir) / f"targets_{task}.pt", task=task)
        patches_path = Path(models_dir) / f"patches_{task}.pt"
        patches = DemoPatches.load(patches_path, task=task) if registration and patches_path.is_file() else None
        return cls(load_ndf(Path(models_dir) / f"ndf_{targets.parent_category}.ckpt", targets.parent_category),
                   load_ndf(Path(models_dir) / f"ndf_{targets.child_category}.ckpt", targets.child_category),
                   targets, settings, patches=patches)

    def run(self, parent_points, child_points, seed: int = 0, views=None, recorder=None,
            localised: tuple[np.ndarray, dict] | None = None, support_z: float | None = None) -> RelationRun:
        """Every step of the chain, recorded. `localised` = (T_B, {role: query pose}) skips the
        localisations (an earlier run's); `recorder` records them otherwise. `support_z`: the
        height objects rest on (`infer_relation`)."""
        import time

        if localised is None:
            res = infer_relation(self.parent_ndf, self.child_ndf, self.targets, parent_points, child_points,
                                 self.settings, seed, recorder, support_z, self.candidates)
            run = RelationRun(res.T_B, res.T_B, {"parent": res.parent_frame.pose, "child": res.child_frame.pose}, res)
            scores = res.parent_frame.scores
            run.candidates = [{"T_B": T, "parent_frame": res.parent_frame.init_poses[i], "score": float(scores[i])}
                              for i, T in zip(res.candidates, res.candidate_T_B())]
        else:
            T_B, frames = localised
            run = RelationRun(np.asarray(T_B, float), np.asarray(T_B, float),
                              {r: np.asarray(f, float) for r, f in frames.items()})
        if self.patches is not None:
            from rndf.inference.local_registration import refine_relation

            t0 = time.perf_counter()
            run.T_B, run.registered_frames, run.registration = refine_relation(
                run.frames["parent"], run.frames["child"], parent_points, child_points, self.patches,
                self.registration)
            run.T_B_registered, run.registration_seconds = run.T_B, time.perf_counter() - t0
        if self.refiner is not None:
            t0 = time.perf_counter()
            run.refinement = self.refiner(parent_points, child_points, run.T_B, seed)
            run.T_B = run.T_B_refined = run.refinement.T_B
            run.refine_seconds = time.perf_counter() - t0
        if views is not None:
            from rndf.inference.clearance import resolve_overlap

            run.clearance = resolve_overlap(run.T_B, parent_points, child_points, views, self.clearance)
            run.T_B = run.clearance.T_B
        self.last = run
        return run

    def infer_relations(self, parent_points, child_points, k: int | None = None, seed: int = 0, views=None,
                        support_z: float | None = None) -> list[np.ndarray]:
        """Up to `k` T_B (4x4), best first, one per distinct minimum of the parent's localisation
        (the `candidates` settings; `k` in place of theirs), each through the rest of the chain
        (registration, refinement, clearance) as `infer_relation`'s. `last` keeps the best's run."""
        from dataclasses import replace

        own = self.candidates or CandidateSettings()
        if k is not None:
            self.candidates, kept = replace(own, k=int(k)), self.candidates
        try:
            best = self.run(parent_points, child_points, seed, views, support_z=support_z)
        finally:
            if k is not None:
                self.candidates = kept
        out = [best.T_B]
        child = best.frames["child"]
        for c in best.candidates[1:]:
            out.append(self.run(parent_points, child_points, seed, views, support_z=support_z,
                                localised=(c["T_B"], {"parent": c["parent_frame"], "child": child})).T_B)
        self.last = best
        return out

    def infer_relation(self, parent_points, child_points, seed: int = 0, views=None,
                       support_z: float | None = None) -> np.ndarray:
        """T_B (4x4). With demo patches, the localised frames are registered onto the clouds
        (`rndf.inference.local_registration`); with a refiner, the energy refines the pose. With
        `views`, the `rndf.sim.DepthViews` the clouds were taken from (objects labelled `parent`
        and `child`), the clearance step follows (`rndf.inference.clearance`): the child is pushed
        out of the parent by the shortest translation that clears it. `support_z`: the height of
        the plane objects rest on (a table top), for the parent's up prior. `last` keeps every step."""
        return self.run(parent_points, child_points, seed, views, support_z=support_z).T_B