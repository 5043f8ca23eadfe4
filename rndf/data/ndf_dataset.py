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


class NDFShards(Dataset):
    """All samples of one split held in memory; each item subsamples points and queries.

    Items are (points (n_points, 3), query (n_query, 3), sdf (n_query,)) float32 tensors.
    The subsampling draws from a generator seeded per (seed, epoch, index), so an epoch is
    reproducible whatever the loader order.
    """

    def __init__(self, data_dir: str | Path, split: str, n_points: int, n_query: int, seed: int = 0):
        self.manifest = read_manifest(data_dir)
        shards = [s for s in self.manifest["shards"] if s["split"] == split]
        if not shards:
            raise RndfError(f"{data_dir}: no {split} shards in the manifest")
        arrays = [load_npz(Path(data_dir) / s["file"]) for s in shards]
        self.points = np.concatenate([a["points"] for a in arrays])
        self.query = np.concatenate([a["query"] for a in arrays])
        self.sdf = np.concatenate([a["sdf"] for a in arrays])
        self.n_points, self.n_query, self.seed, self.epoch = n_points, n_query, seed, 0

    def __len__(self) -> int:
        return len(self.points)

    def __getitem__(self, i: int):
        rng = np.random.default_rng((self.seed, self.epoch, i))
        p = self.points[i]
        pi = rng.choice(len(p), self.n_points, replace=len(p) < self.n_points)
        qi = rng.choice(len(self.query[i]), self.n_query, replace=len(self.query[i]) < self.n_query)
        return (torch.from_numpy(p[pi]), torch.from_numpy(self.query[i][qi]),
                torch.from_numpy(self.sdf[i][qi]))
