"""Training samples for the relation energy: augmented demonstrations with a perturbed child.

Each sample takes one demo's final configuration (parent and child clouds, world frame) and
applies, with a seed derived from (seed, index) so that the same index always gives the same
sample (spec A3's augmentations):

- anisotropic scaling and skew of the whole scene about the parent's centroid (both objects
  together, so the relation stays the demonstrated one);
- occlusion: each cloud keeps only the points visible from a random camera (Open3D hidden point
  removal), with probability `occlusion_p`;
- a random cut plane through each cloud with probability `cut_p`, keeping the larger side;
- per-point Gaussian noise.

The child is then moved by a random rigid motion about its centroid, translation uniform in
+-`max_translation` per axis and Euler angles uniform in +-`max_rotation_deg`; the energy is trained
to undo it. With `hold_fraction` > 0, that fraction of the samples has its motion scaled down by
`hold_scale` (millimetres and a degree or so at the defaults): there the energy learns to stay
where it is, so that its minimum is the true pose and not merely near it (`benchmarks/ebm_basin.py`
measures how far from the oracle an energy moves a child started there).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
from scipy.spatial.transform import Rotation
from torch.utils.data import Dataset

from rndf.errors import RndfError
from rndf.io import rng_for
from rndf.settings import AugmentConfig, PerturbationConfig


def _resample(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    return points[rng.choice(len(points), n, replace=len(points) < n)]


def _visible(points: np.ndarray, rng: np.random.Generator, distance: float) -> np.ndarray:
    """The points an Open3D hidden-point-removal camera sees from a random direction above the
    horizon (at least a third of the cloud is kept, else the cloud is returned whole)."""
    import open3d as o3d

    d = rng.normal(size=3)
    d[2] = abs(d[2]) + 0.2
    d /= np.linalg.norm(d)
    centre = points.mean(0)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    radius = distance * 100.0
    _, idx = cloud.hidden_point_removal((centre + distance * d).tolist(), radius)
    return points[idx] if len(idx) >= len(points) // 3 else points


def _cut(points: np.ndarray, rng: np.random.Generator, keep_min: float) -> np.ndarray:
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    proj = (points - points.mean(0)) @ n
    threshold = np.quantile(proj, 1.0 - rng.uniform(keep_min, 1.0))
    kept = points[proj >= threshold]
    return kept if len(kept) >= 16 else points


def augment_scene(parent: np.ndarray, child: np.ndarray, cfg: AugmentConfig, rng: np.random.Generator
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Augmented (parent (N_p, 3), child (N_c, 3)) world clouds of one demo configuration."""
    A = np.diag(1.0 + rng.uniform(-cfg.scale_spread, cfg.scale_spread, 3))
    off = rng.uniform(-cfg.skew, cfg.skew, (3, 3))
    np.fill_diagonal(off, 0.0)
    A = A + off
    origin = parent.mean(0)
    out = []
    for pts, n in ((parent, cfg.n_parent_points), (child, cfg.n_child_points)):
        pts = (pts - origin) @ A.T + origin
        if rng.uniform() < cfg.occlusion_p:
            pts = _visible(pts, rng, cfg.camera_distance)
        if rng.uniform() < cfg.cut_p:
            pts = _cut(pts, rng, cfg.cut_keep_min)
        pts = _resample(pts, n, rng)
        out.append(pts + rng.normal(scale=cfg.noise_std, size=pts.shape))
    return out[0], out[1]


def perturbation(cfg: PerturbationConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(rotation (3, 3), translation (3,)) of a random small rigid motion; a `hold_fraction` of
    them `hold_scale` times smaller. The hold draw comes last and only when `hold_fraction` > 0,
    so that energies trained without it see the same samples as before it existed."""
    angles = np.deg2rad(rng.uniform(-cfg.max_rotation_deg, cfg.max_rotation_deg, 3))
    t = rng.uniform(-cfg.max_translation, cfg.max_translation, 3)
    if cfg.hold_fraction > 0.0 and rng.uniform() < cfg.hold_fraction:
        angles, t = angles * cfg.hold_scale, t * cfg.hold_scale
    return Rotation.from_euler("xyz", angles).as_matrix(), t


class EBMSamples(Dataset):
    """`length` deterministic samples drawn from the demos' final configurations.

    `clouds_from` as in `Demo.placed_clouds`: the placed configuration's clouds as observed
    there (`final`) or observed apart and moved there (`start`)."""

    def __init__(self, demos: Sequence, cfg: AugmentConfig, length: int, seed: int, tag: str = "train",
                 clouds_from: str = "final", motion: PerturbationConfig | None = None):
        if not demos:
            raise RndfError("no demonstrations to train the relation energy on")
        self.clouds = [tuple(np.asarray(c, float) for c in d.placed_clouds(clouds_from)) for d in demos]
        for k, (p, c) in enumerate(self.clouds):
            if len(p) < 32 or len(c) < 32:
                raise RndfError(f"demo {k}: {len(p)} parent / {len(c)} child points; too few to train on")
        self.cfg, self.length, self.seed, self.tag = cfg, int(length), int(seed), tag
        self.motion = motion or PerturbationConfig()

    def __len__(self) -> int:
        return self.length

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        rng = rng_for(self.seed, "ebm", self.tag, int(i))
        parent, child = self.clouds[int(rng.integers(len(self.clouds)))]
        parent, child = augment_scene(parent, child, self.cfg, rng)
        R, t = perturbation(self.motion, rng)
        centre = child.mean(0)
        start = (child - centre) @ R.T + centre + t
        return {"parent": torch.tensor(parent, dtype=torch.float32),
                "child_true": torch.tensor(child, dtype=torch.float32),
                "child_start": torch.tensor(start, dtype=torch.float32)}
