"""Semantic keypoint transfer between unseen instances: the NDF descriptor-quality gate.

Instance A stands upright; a Gaussian query set around one of its semantic frames gives target
descriptors. Instance B is held in a uniformly random orientation in the air; both are observed
as rendered, segmented clouds. Localising the query set on B maps A's semantic point onto B;
the error is its distance to B's own semantic point.
"""

from __future__ import annotations

import time
from typing import Mapping, Sequence

import numpy as np
import torch

from rndf.geometry import make_pose, random_rotation, transform_points, yaw_rotation
from rndf.inference.localize import localize_frame, procrustes_init
from rndf.models.ndf import NDF
from rndf.objects.instance import ObjectInstance
from rndf.sim import Scene, cameras_from_config
from rndf.settings import TransferConfig

GATE_FRAMES = {"mug": ["handle", "rim"], "bowl": ["rim"], "bottle": ["bottom"], "rack": ["peg_tip"],
               "container": ["floor"]}


def observe_cloud(scene: Scene, body: int, n_points: int, rng: np.random.Generator) -> np.ndarray:
    """The gate's observation: `body` rendered by the reference cameras, `n_points` drawn."""
    cloud = scene.observe(cameras_from_config(scene.cfg["cameras"]), [body])[body]
    return cloud[rng.choice(len(cloud), n_points, replace=len(cloud) < n_points)]


def upright_pose(rng: np.random.Generator, top: float) -> np.ndarray:
    """The gate's pose of A: standing on the table at a random yaw."""
    return make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (0.5, 0.0, top))


def in_air_pose(rng: np.random.Generator, instance: ObjectInstance, top: float) -> np.ndarray:
    """The gate's pose of B: a uniformly random orientation, its box centre held 17 cm above the table."""
    lo, hi = (np.asarray(v) for v in instance.meta["bounds"])
    R = random_rotation(rng)
    centre = np.array([0.5 + rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), top + 0.17])
    return make_pose(R, centre - R @ ((lo + hi) / 2))


def transfer_errors(ndf: NDF, instances: Sequence[ObjectInstance], frame: str, scene_cfg: Mapping,
                    cfg: TransferConfig) -> dict:
    rng = np.random.default_rng(cfg.seed)
    errors, seconds, diag, pairs = [], [], [], []
    with Scene(scene_cfg) as scene:
        top = scene.table_top
        for _ in range(cfg.n_pairs):
            ia, ib = rng.choice(len(instances), 2, replace=False)
            a, b = instances[ia], instances[ia if cfg.same_instance else ib]
            pairs.append([a.name, b.name])
            pose_a = upright_pose(rng, top)
            body = scene.add_object(a, pose_a, fixed=True)
            cloud_a = observe_cloud(scene, body, cfg.n_points, rng)
            scene.remove(body)
            pose_b = in_air_pose(rng, b, top)
            body = scene.add_object(b, pose_b, fixed=True)
            cloud_b = observe_cloud(scene, body, cfg.n_points, rng)
            scene.remove(body)

            point_a = transform_points(pose_a, a.frame(frame)[0][None])[0]
            query = rng.normal(size=(cfg.n_query, 3)) * cfg.query_std
            query -= query.mean(0)
            t0 = time.perf_counter()
            with torch.no_grad():
                target = ndf.descriptors(torch.tensor(cloud_a[None], dtype=torch.float32),
                                         torch.tensor((query + point_a)[None], dtype=torch.float32))[0]
            rots = trans = None
            if cfg.procrustes_inits:
                rots, trans = procrustes_init(ndf, cloud_a, make_pose(None, point_a), cloud_b,
                                              n=cfg.procrustes_inits, seed=int(rng.integers(1 << 30)))
            res = localize_frame(ndf, cloud_b, query, target, n_inits=cfg.n_inits, n_iters=cfg.n_iters,
                                 lr=cfg.lr, seed=int(rng.integers(1 << 30)), init_rotations=rots,
                                 init_translations=trans)
            seconds.append(time.perf_counter() - t0)
            # B's copies of the frame count as well (frame_1, frame_2, ...: the pegs of a rack of several)
            copies = [frame, *(f"{frame}_{k}" for k in range(1, len(b.frames)) if f"{frame}_{k}" in b.frames)]
            truths = [transform_points(pose_b, b.frame(f)[0][None])[0] for f in copies]
            truth = min(truths, key=lambda t: float(np.linalg.norm(res.pose[:3, 3] - t)))
            errors.append(float(np.linalg.norm(res.pose[:3, 3] - truth)))
            if cfg.diagnose:
                # the same part of B, in the orientation A's query set has relative to A
                rot = pose_b[:3, :3] @ pose_a[:3, :3].T
                start = localize_frame(ndf, cloud_b, query, target, n_inits=1, n_iters=cfg.n_iters,
                                       lr=cfg.lr, init_rotations=rot[None], init_translations=truth[None])
                diag.append({"found_loss": res.loss, "true_loss": float(start.loss_curve[0, 0]),
                             "from_truth_loss": start.loss,
                             "from_truth_drift_m": float(np.linalg.norm(start.pose[:3, 3] - truth)),
                             # the miss in B's object frame: which way it slides (along a floor, up a wall)
                             "error_in_object_m": (pose_b[:3, :3].T @ (res.pose[:3, 3] - truth)).tolist()})
    return {**transfer_summary(frame, errors), "seconds_per_pair": float(np.mean(seconds)), "errors_m": errors,
            "instances": pairs,
            **({"diagnosis": diag} if cfg.diagnose else {})}


def transfer_summary(frame: str, errors: Sequence[float]) -> dict:
    """The gate's figures of one frame from its per-pair errors (metres)."""
    e = np.asarray(errors)
    return {"frame": frame, "n_pairs": len(e), "median_m": float(np.median(e)),
            "p90_m": float(np.percentile(e, 90)), "within_2.5cm": float((e <= 0.025).mean()),
            "mean_m": float(e.mean())}
