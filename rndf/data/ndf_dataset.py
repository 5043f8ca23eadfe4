"""The NDF training shards of one category as a torch Dataset."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from rndf.errors import RndfError
from rndf.io import load_npz


def read_manifest(data_dir: str | Path) -> dict:
    path = Path(data_dir) / "manifest.json"
    if not path.is_file():
        raise RndfError(f"{path} does not exist; run `python -m pipelines.make_ndf_data` (or dvc repro) first")
    return json.loads(path.read_text())


SYMMETRIES = ("none", "axial", "box", "box_long")
# mirror-symmetric in x and y: targets |x|, |y| and a heading known up to sign
MIRROR_SYMMETRIES = ("box", "box_long")


def canonical_targets(box: np.ndarray, symmetry: str) -> np.ndarray:
    """What of a query's canonical box coordinates (..., 3) a rotation-equivariant model can know.

    `none`: all three (the category has a canonical heading, e.g. a mug's handle at +x);
    `axial`: (distance from the z axis, z, 0), for shapes of revolution whose yaw means nothing;
    `box`: (|x|, |y|, z), for shapes mirror-symmetric in x and y (a rectangular container);
    `box_long`: the same, in the axes `geometric_axes` orders (x the longer horizontal side).
    """
    if symmetry == "none":
        return box
    if symmetry == "axial":
        return np.stack([np.hypot(box[..., 0], box[..., 1]), box[..., 2], np.zeros_like(box[..., 2])], -1)
    if symmetry in MIRROR_SYMMETRIES:
        return np.stack([np.abs(box[..., 0]), np.abs(box[..., 1]), box[..., 2]], -1)
    raise RndfError(f"canonical symmetry must be one of {SYMMETRIES}, not {symmetry!r}")


def canonical_box(meta: dict) -> tuple[np.ndarray, np.ndarray]:
    """(centre, half extents) of an instance's bounding box (its metadata's `bounds`, canonical
    metres): canonical box coordinates are (x - centre) / half."""
    lo, hi = (np.asarray(b, float) for b in meta["bounds"])
    return (lo + hi) / 2, np.maximum((hi - lo) / 2, 1e-6)


def geometric_axes(half: np.ndarray, symmetry: str) -> np.ndarray:
    """(..., 3) order of an instance's canonical axes in its training targets, from its half extents.

    The generator's axes except for `box_long`, which calls the longer horizontal side x: a
    rotation-equivariant model can tell a container's long side from its short one, not which of the
    two the generator called x (16 of the 50 procedural containers have x as the shorter side, so
    under `box` their heading and box-coordinate targets contradict the others')."""
    half = np.asarray(half)
    order = np.broadcast_to(np.arange(3), half.shape).copy()
    if symmetry == "box_long":
        order[half[..., 0] < half[..., 1]] = (1, 0, 2)
    return order


def canonical_mask(symmetry: str) -> np.ndarray:
    return np.array([1.0, 1.0, 0.0 if symmetry == "axial" else 1.0], np.float32)


class NDFShards(Dataset):
    """All samples of one split held in memory; each item subsamples points and queries.

    Items are (points (n_points, 3), query (n_query, 3), sdf (n_query,)) float32 tensors, plus
    canonical targets (n_query, 3) when `objects_dir` and `symmetry` are given: each query's
    coordinates in its instance's unscaled canonical frame, relative to the centre of the
    instance's bounding box in units of its half extents (see `canonical_targets`), and the
    object's frame (3, 3); with `part_frames` (names of the instances' semantic frames) too, each
    query's offset in metres to each of those frames in the sample's pose (n_query, K, 3); its norm
    is the distance.
    The subsampling draws from a generator seeded per (seed, epoch, index), so an epoch is
    reproducible whatever the loader order.
    """

    def __init__(self, data_dir: str | Path, split: str, n_points: int, n_query: int, seed: int = 0,
                 objects_dir: str | Path | None = None, symmetry: str | None = None,
                 part_frames: list[str] | None = None):
        self.manifest = read_manifest(data_dir)
        shards = [s for s in self.manifest["shards"] if s["split"] == split]
        if not shards:
            raise RndfError(f"{data_dir}: no {split} shards in the manifest")
        arrays = [load_npz(Path(data_dir) / s["file"]) for s in shards]
        self.points = np.concatenate([a["points"] for a in arrays])
        self.query = np.concatenate([a["query"] for a in arrays])
        self.sdf = np.concatenate([a["sdf"] for a in arrays])
        self.n_points, self.n_query, self.seed, self.epoch = n_points, n_query, seed, 0
        self.canonical, self.parts = None, None
        if objects_dir is not None and symmetry is not None:
            names = [n for s in shards for n in s["instances"]]
            metas = self._instance_metas(set(names), Path(objects_dir))
            pose = np.concatenate([a["pose"] for a in arrays]).astype(np.float64)
            scale = np.concatenate([a["scale"] for a in arrays]).astype(np.float64)
            self.canonical, self.frame = self._canonical(metas, names, pose, scale, symmetry)
            if part_frames:
                self.parts = self._part_positions(metas, names, pose, scale, list(part_frames), Path(objects_dir))
        elif part_frames:
            raise RndfError("part-frame targets need objects_dir and symmetry (the canonical targets)")

    @staticmethod
    def _instance_metas(names, objects_dir: Path) -> dict[str, dict]:
        metas = {}
        for name in names:
            meta = objects_dir / f"{name}.json"
            if not meta.is_file():
                raise RndfError(f"{meta} does not exist: the canonical-coordinate loss needs the "
                                "objects the NDF samples were made from (dvc repro objects)")
            metas[name] = json.loads(meta.read_text())
        return metas

    @staticmethod
    def _part_positions(metas, names, pose, scale, part_frames: list[str], objects_dir: Path) -> np.ndarray:
        """(B, K, 3) world positions of each sample's semantic frames (its pose and scaling applied)."""
        origins = {}
        for name, meta in metas.items():
            frames = meta.get("frames", {})
            missing = [f for f in part_frames if f not in frames]
            if missing:
                raise RndfError(f"{objects_dir / name}.json has no frame {', '.join(missing)} (it has "
                                f"{', '.join(sorted(frames)) or 'none'}): set part_frames for this category "
                                "to frames every instance has")
            origins[name] = np.array([frames[f]["origin"] for f in part_frames], np.float64)
        local = np.stack([origins[n] for n in names]) * scale[:, None, :]
        return (np.einsum("bij,bkj->bki", pose[:, :3, :3], local) + pose[:, None, :3, 3]).astype(np.float32)

    def _canonical(self, metas, names, pose, scale, symmetry: str) -> tuple[np.ndarray, np.ndarray]:
        boxes = {name: canonical_box(meta) for name, meta in metas.items()}
        centre = np.stack([boxes[n][0] for n in names])
        half = np.stack([boxes[n][1] for n in names])
        rel = self.query.astype(np.float64) - pose[:, None, :3, 3]
        local = np.einsum("bmi,bij->bmj", rel, pose[:, :3, :3]) / scale[:, None, :]
        # the sample's own extents: an anisotropic scaling can swap a near-square container's sides
        order = geometric_axes(half * scale, symmetry)                              # (B, 3)
        box = np.take_along_axis((local - centre[:, None]) / half[:, None], order[:, None, :], -1)
        heading = np.take_along_axis(pose[:, :3, :3], order[:, None, :1], -1)[..., 0]   # the axis called x
        # the object's frame in the world: up axis, heading axis, box centre (columns)
        frame = np.stack([pose[:, :3, 2], heading,
                          np.einsum("bij,bj->bi", pose[:, :3, :3], centre * scale) + pose[:, :3, 3]], -1)
        return canonical_targets(box, symmetry).astype(np.float32), frame.astype(np.float32)

    def __len__(self) -> int:
        return len(self.points)

    def __getitem__(self, i: int):
        rng = np.random.default_rng((self.seed, self.epoch, i))
        p = self.points[i]
        pi = rng.choice(len(p), self.n_points, replace=len(p) < self.n_points)
        qi = rng.choice(len(self.query[i]), self.n_query, replace=len(self.query[i]) < self.n_query)
        item = (torch.from_numpy(p[pi]), torch.from_numpy(self.query[i][qi]),
                torch.from_numpy(self.sdf[i][qi]))
        if self.canonical is not None:
            item += (torch.from_numpy(self.canonical[i][qi]), torch.from_numpy(self.frame[i]))
        if self.parts is not None:
            q = self.query[i][qi]
            item += (torch.from_numpy((self.parts[i][None] - q[:, None, :]).astype(np.float32)),)
        return item
