"""Patch Match baseline: register the test clouds to a demonstration's and reuse its T_B.

Global registration on FPFH features (Open3D) by RANSAC, refined by point-to-plane ICP. With A
the demo parent -> test parent registration and C the demo child (start) -> test child one,
the test child moves by T_B = A T_child_final T_child_start^-1 C^-1. The demo whose two
registrations fit best (product of fitnesses) is used.

`ransac="open3d"` is Open3D's feature-matching RANSAC: it runs in parallel threads and, with its
seed set, still depends on the thread schedule (isl-org/Open3D#7475), so the same trial can give
another pose. `ransac="seeded"` is this module's own: mutual nearest neighbours in feature space,
(all nearest ones where too few are mutual), hypotheses of three correspondences drawn from a
numpy generator seeded by `seed`, Open3D's edge-length and distance checks, the hypothesis with
the most correspondences within the distance (then the lowest RMSE) refitted on them: the same
inputs and seed give the same coarse pose (Open3D's ICP after it sums in parallel threads, so
the refined pose can still differ by float rounding, amplified over its iterations).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from rndf.errors import RndfError
from rndf.geometry import transform_points
from rndf.settings import Ransac, PatchMatchSettings


@dataclass
class Registration:
    transform: np.ndarray   # 4x4, source -> target
    fitness: float
    rmse: float


class PreparedCloud:
    """A cloud ready to register: voxel-downsampled with normals and FPFH features, computed once
    however many registrations use it (a test cloud meets every demo; a demo's, every trial)."""

    def __init__(self, points: np.ndarray, voxel: float):
        import open3d as o3d

        if len(points) < 10:
            raise RndfError(f"a cloud of {len(points)} points cannot be registered (object out of view?)")
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, dtype=np.float64)))
        self.voxel = float(voxel)
        self.down = pc.voxel_down_sample(voxel)
        self.down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2 * voxel, max_nn=30))
        self.fpfh = o3d.pipelines.registration.compute_fpfh_feature(
            self.down, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * voxel, max_nn=100))
        self.points = np.asarray(self.down.points)
        self.features = np.asarray(self.fpfh.data).T
        self._tree = None

    @property
    def feature_tree(self):
        """A k-d tree over the features (for the seeded RANSAC's nearest neighbours)."""
        from scipy.spatial import cKDTree

        if self._tree is None:
            self._tree = cKDTree(self.features)
        return self._tree


def _prepared(cloud, voxel: float) -> PreparedCloud:
    if isinstance(cloud, PreparedCloud):
        if cloud.voxel != float(voxel):
            raise RndfError(f"a cloud prepared at voxel {cloud.voxel} registered at voxel {voxel}")
        return cloud
    return PreparedCloud(cloud, voxel)


RANSAC_KINDS = tuple(k.value for k in Ransac)
_EDGES = np.array([(0, 1), (1, 2), (0, 2)])      # the three edges of a hypothesis' triangle


def kabsch(src: np.ndarray, tgt: np.ndarray) -> np.ndarray:
    """(B, K, 3), (B, K, 3) -> (B, 4, 4): the rigid transforms taking each `src` set onto `tgt`
    in the least-squares sense (no reflection)."""
    cs, ct = src.mean(1, keepdims=True), tgt.mean(1, keepdims=True)
    H = np.einsum("bki,bkj->bij", src - cs, tgt - ct)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(np.einsum("bij,bjk->bik", Vt.transpose(0, 2, 1), U.transpose(0, 2, 1))))
    D = np.tile(np.eye(3), (len(src), 1, 1))
    D[:, 2, 2] = d
    R = Vt.transpose(0, 2, 1) @ D @ U.transpose(0, 2, 1)
    T = np.tile(np.eye(4), (len(src), 1, 1))
    T[:, :3, :3] = R
    T[:, :3, 3] = ct[:, 0] - np.einsum("bij,bj->bi", R, cs[:, 0])
    return T


def mutual_matches(src_features: np.ndarray, tgt_features: np.ndarray, min_share: float = 0.1,
                   src_tree=None, tgt_tree=None) -> np.ndarray:
    """(K, 2) index pairs (source, target) that are each other's nearest neighbour in feature space;
    where fewer than `min_share` of the source points have one (a smooth or symmetric object's
    features are alike), every source point with its nearest target (as Open3D falls back).
    `src_tree`, `tgt_tree`: k-d trees over the features, when already built."""
    from scipy.spatial import cKDTree

    to_tgt = (tgt_tree or cKDTree(tgt_features)).query(src_features)[1]
    to_src = (src_tree or cKDTree(src_features)).query(tgt_features)[1]
    s = np.flatnonzero(to_src[to_tgt] == np.arange(len(src_features)))
    if len(s) < min_share * len(src_features):
        s = np.arange(len(src_features))
    return np.stack([s, to_tgt[s]], axis=1)


def seeded_ransac(src: np.ndarray, tgt: np.ndarray, matches: np.ndarray, dist: float, iters: int, seed: int,
                  edge_similarity: float = 0.9, chunk: int = 2000) -> np.ndarray:
    """4x4 transform of `src` (N, 3) onto `tgt` (M, 3) from the correspondences `matches` (K, 2),
    deterministic for a seed; the identity when fewer than three correspondences exist."""
    if len(matches) < 3:
        return np.eye(4)
    rng = np.random.default_rng(int(seed))
    ps, pt = src[matches[:, 0]], tgt[matches[:, 1]]
    best = (-1, np.inf, np.eye(4))
    for start in range(0, int(iters), chunk):
        pick = rng.integers(0, len(matches), (min(chunk, iters - start), 3))
        pick = pick[(pick[:, 0] != pick[:, 1]) & (pick[:, 1] != pick[:, 2]) & (pick[:, 0] != pick[:, 2])]
        s, t = ps[pick], pt[pick]                                   # (B, 3, 3)
        ls = np.linalg.norm(s[:, _EDGES[:, 0]] - s[:, _EDGES[:, 1]], axis=2)
        lt = np.linalg.norm(t[:, _EDGES[:, 0]] - t[:, _EDGES[:, 1]], axis=2)
        ok = ((ls > edge_similarity * lt) & (lt > edge_similarity * ls)).all(1)
        if not ok.any():
            continue
        T = kabsch(s[ok], t[ok])
        moved = np.einsum("bij,bkj->bki", T[:, :3, :3], s[ok]) + T[:, None, :3, 3]
        T = T[(np.linalg.norm(moved - t[ok], axis=2) < dist).all(1)]
        if not len(T):
            continue
        err = np.linalg.norm(np.einsum("bij,kj->bki", T[:, :3, :3], ps) + T[:, None, :3, 3] - pt, axis=2)
        inside = err < dist
        count = inside.sum(1)
        rmse = np.sqrt(np.where(inside, err ** 2, 0).sum(1) / np.maximum(count, 1))
        k = np.lexsort((rmse, -count))[0]                          # most inliers, then lowest RMSE
        if count[k] > best[0] or (count[k] == best[0] and rmse[k] < best[1]):
            best = (int(count[k]), float(rmse[k]), T[k])
    count, _, T = best
    if count < 3:
        return T
    inliers = np.linalg.norm(transform_points(T, ps) - pt, axis=1) < dist
    return kabsch(ps[inliers][None], pt[inliers][None])[0]


def register(source, target, voxel: float = PatchMatchSettings.voxel, seed: int = 0,
             ransac_iters: int = PatchMatchSettings.ransac_iters, ransac: str = PatchMatchSettings.ransac
             ) -> Registration:
    """Rigid transform taking `source` onto `target`: (N, 3) clouds or `PreparedCloud`s."""
    import open3d as o3d

    if ransac not in RANSAC_KINDS:
        raise RndfError(f"patch match ransac must be one of {', '.join(RANSAC_KINDS)}, not '{ransac}'")
    reg = o3d.pipelines.registration
    source, target = _prepared(source, voxel), _prepared(target, voxel)
    src, src_f, tgt, tgt_f = source.down, source.fpfh, target.down, target.fpfh
    dist = 1.5 * voxel
    if ransac == "seeded":
        matches = mutual_matches(source.features, target.features, src_tree=source.feature_tree,
                                 tgt_tree=target.feature_tree)
        coarse = seeded_ransac(source.points, target.points, matches, dist, ransac_iters, seed)
    else:
        o3d.utility.random.seed(int(seed))
        coarse = reg.registration_ransac_based_on_feature_matching(
            src, tgt, src_f, tgt_f, True, dist, reg.TransformationEstimationPointToPoint(False), 3,
            [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(dist)],
            reg.RANSACConvergenceCriteria(ransac_iters, 0.999)).transformation
    fine = reg.registration_icp(src, tgt, dist, coarse, reg.TransformationEstimationPointToPlane())
    return Registration(np.asarray(fine.transformation), float(fine.fitness), float(fine.inlier_rmse))


def demo_clouds(demos: Sequence, voxel: float) -> list[tuple[PreparedCloud, PreparedCloud]]:
    """Each demo's (placed parent, starting child) clouds prepared for registration."""
    return [(PreparedCloud(d.parent_final_cloud, voxel), PreparedCloud(d.child_start_cloud, voxel)) for d in demos]


def patch_match_relation(demos: Sequence, parent_points: np.ndarray, child_points: np.ndarray,
                         settings: PatchMatchSettings | None = None, seed: int = 0,
                         prepared: Sequence[tuple[PreparedCloud, PreparedCloud]] | None = None
                         ) -> tuple[np.ndarray, dict]:
    """T_B for the test clouds from the best-fitting demonstration; also what was chosen.
    `prepared`: `demo_clouds(demos, settings.voxel)`, when the demos meet many trials."""
    if not demos:
        raise RndfError("patch match needs at least one demonstration")
    s = settings or PatchMatchSettings()
    voxel, ransac_iters, ransac = s.voxel, s.ransac_iters, s.ransac
    prepared = demo_clouds(demos, voxel) if prepared is None else prepared
    parent, child = PreparedCloud(parent_points, voxel), PreparedCloud(child_points, voxel)
    best = None
    for k, (d_parent, d_child) in enumerate(prepared):
        a = register(d_parent, parent, voxel, seed + 2 * k, ransac_iters, ransac)
        c = register(d_child, child, voxel, seed + 2 * k + 1, ransac_iters, ransac)
        score = a.fitness * c.fitness
        if best is None or score > best[0]:
            best = (score, k, a, c)
    score, k, a, c = best
    d = demos[k]
    T_B = a.transform @ d.child_final @ np.linalg.inv(d.child_start) @ np.linalg.inv(c.transform)
    return T_B, {"demo": k, "parent_fitness": a.fitness, "child_fitness": c.fitness}
