"""Objects from an unsegmented scene cloud: the table plane removed, the workspace cropped, the
rest clustered (R-NDF supp. A4: the real robot's crop and clustering).

    seg = segment_scene(points, SegmentationConfig(), seed=0)
    seg.clusters        # list of (N_i, 3) arrays, largest first
    seg.plane           # (a, b, c, d): the table, a x + b y + c z + d = 0, normal up

Open3D's RANSAC plane fit (`PointCloud.segment_plane`, seeded through `open3d.utility.random`)
finds the table; points within `plane_distance` of it or below it go; DBSCAN
(`PointCloud.cluster_dbscan`) on a voxel-downsampled copy groups the rest, each full-resolution
point taking its voxel's cluster. Which cluster is which object is `rndf.perception.roles`'.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rndf.errors import RndfError
from rndf.settings import SegmentationConfig


@dataclass
class Segmentation:
    clusters: list[np.ndarray]                  # (N_i, 3) world points, largest first
    indices: list[np.ndarray]                   # each cluster's indices into the input cloud
    plane: np.ndarray                           # (4,) a, b, c, d with (a, b, c) the unit normal, up
    counts: dict = field(default_factory=dict)  # points: input, table, outside, clustered, dropped


def segment_scene(points: np.ndarray, cfg: SegmentationConfig, seed: int, centre=(0.0, 0.0)) -> Segmentation:
    """The objects of a scene cloud (world frame, z up) standing on a table around `centre` (x, y)."""
    import open3d as o3d

    points = np.asarray(points, np.float64)
    if len(points) < 3:
        raise RndfError(f"scene cloud: {len(points)} points; nothing to segment")
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    o3d.utility.random.seed(int(seed) % (1 << 31))
    plane, _ = pcd.segment_plane(cfg.plane_distance, 3, cfg.plane_iterations)
    plane = np.asarray(plane, np.float64)
    plane /= np.linalg.norm(plane[:3])
    if plane[2] < 0:
        plane = -plane
    if plane[2] < 0.9:
        raise RndfError(f"scene cloud: the largest plane is tilted {np.degrees(np.arccos(plane[2])):.0f} degrees "
                        "from horizontal; is the table in view?")
    height = points @ plane[:3] + plane[3]
    dx, dy = np.abs(points[:, 0] - centre[0]), np.abs(points[:, 1] - centre[1])
    table = height <= max(cfg.plane_distance, cfg.above_table)
    inside = ~table & (dx <= cfg.workspace_half[0]) & (dy <= cfg.workspace_half[1]) & (height <= cfg.max_height)
    keep = np.flatnonzero(inside)
    counts = {"input": len(points), "table": int(table.sum()), "outside": int((~table & ~inside).sum())}
    if len(keep) == 0:
        return Segmentation([], [], plane, {**counts, "clustered": 0, "dropped": 0})
    # DBSCAN on one point per voxel, every point then labelled by its voxel
    voxel_of = np.floor(points[keep] / cfg.voxel).astype(np.int64)
    _, first, inverse = np.unique(voxel_of, axis=0, return_index=True, return_inverse=True)
    down = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points[keep][first]))
    labels = np.asarray(down.cluster_dbscan(cfg.eps, cfg.min_points), np.int64)[inverse.ravel()]
    clusters, indices, dropped = [], [], int((labels < 0).sum())
    for k in range(int(labels.max()) + 1 if len(labels) else 0):
        idx = keep[labels == k]
        if len(idx) < cfg.min_cluster_points:
            dropped += len(idx)
            continue
        indices.append(idx)
    indices.sort(key=lambda i: (-len(i), int(i[0])))
    clusters = [points[i] for i in indices]
    counts.update(clustered=int(sum(len(i) for i in indices)), dropped=dropped)
    return Segmentation(clusters, indices, plane, counts)
