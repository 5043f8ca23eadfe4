"""Patch Match baseline: register the test clouds to a demonstration's and reuse its T_B.

Global registration with Open3D (FPFH features + RANSAC), refined by point-to-plane ICP. With A
the demo parent -> test parent registration and C the demo child (start) -> test child one,
the test child moves by T_B = A T_child_final T_child_start^-1 C^-1. The demo whose two
registrations fit best (product of fitnesses) is used.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from rndf.errors import RndfError


@dataclass
class Registration:
    transform: np.ndarray   # 4x4, source -> target
    fitness: float
    rmse: float


def _cloud(points: np.ndarray, voxel: float):
    import open3d as o3d

    if len(points) < 10:
        raise RndfError(f"a cloud of {len(points)} points cannot be registered (object out of view?)")
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=np.float64)))
    down = pc.voxel_down_sample(voxel)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
    fpfh = o3d.pipelines.registration.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100))
    return down, fpfh


def register(source: np.ndarray, target: np.ndarray, voxel: float = 0.005, seed: int = 0,
             ransac_iters: int = 20000) -> Registration:
    """Rigid transform taking `source` (N, 3) onto `target` (M, 3)."""
    import open3d as o3d

    reg = o3d.pipelines.registration
    o3d.utility.random.seed(int(seed))
    src, src_f = _cloud(source, voxel)
    tgt, tgt_f = _cloud(target, voxel)
    dist = 1.5 * voxel
    coarse = reg.registration_ransac_based_on_feature_matching(
        src, tgt, src_f, tgt_f, True, dist, reg.TransformationEstimationPointToPoint(False), 3,
        [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(dist)],
        reg.RANSACConvergenceCriteria(ransac_iters, 0.999))
    fine = reg.registration_icp(src, tgt, dist, coarse.transformation,
                                reg.TransformationEstimationPointToPlane())
    return Registration(np.asarray(fine.transformation), float(fine.fitness), float(fine.inlier_rmse))


def patch_match_relation(demos: Sequence, parent_points: np.ndarray, child_points: np.ndarray,
                         voxel: float = 0.005, seed: int = 0, ransac_iters: int = 20000
                         ) -> tuple[np.ndarray, dict]:
    """T_B for the test clouds from the best-fitting demonstration; also what was chosen."""
    if not demos:
        raise RndfError("patch match needs at least one demonstration")
    best = None
    for k, d in enumerate(demos):
        a = register(d.parent_final_cloud, parent_points, voxel, seed + 2 * k, ransac_iters)
        c = register(d.child_start_cloud, child_points, voxel, seed + 2 * k + 1, ransac_iters)
        score = a.fitness * c.fitness
        if best is None or score > best[0]:
            best = (score, k, a, c)
    score, k, a, c = best
    d = demos[k]
    T_B = a.transform @ d.child_final @ np.linalg.inv(d.child_start) @ np.linalg.inv(c.transform)
    return T_B, {"demo": k, "parent_fitness": a.fitness, "child_fitness": c.fitness}
