"""Stage 3, ndf_data: rendered point clouds with SDF-labelled query points, in shards.

Each sample places one training instance, randomly scaled (sometimes anisotropically) and posed
(upright on the table with a random yaw, or an arbitrary SO(3) rotation held in the air), renders
it with 1-4 random cameras, and pairs the fused segmented cloud with query points whose signed
distances are expressed in the same world frame and scale. Sample k depends only on
(seed, category, split, k), so shards can be generated in any order or in parallel.
"""

from __future__ import annotations

import multiprocessing as mp
from pathlib import Path
from typing import Mapping

import numpy as np

from rndf.errors import RndfError
from rndf.geometry import make_pose, random_rotation, transform_points, yaw_rotation
from rndf.io import (atomic_dir, ensure_dir, load_npz, rng_for, sha256_file, write_json, write_npz)
from rndf.objects.instance import ObjectInstance, list_instances
from rndf.objects.meshio import load_mesh
from rndf.sdf import signed_distance
from rndf.sim.cameras import random_cameras
from rndf.sim.scene import Scene

MIN_POINTS = 64   # fewer observed points than this and the sample is re-rendered from new cameras


class SampleMaker:
    """Holds one PyBullet scene and the per-instance data a worker needs."""

    def __init__(self, instances: list[ObjectInstance], sdf_dir: Path, scene_cfg: Mapping,
                 cfg: Mapping, sizes: Mapping):
        self.instances, self.sdf_dir, self.cfg, self.sizes = instances, sdf_dir, cfg, sizes
        self.scene = Scene(scene_cfg)
        self._cache: dict[str, tuple] = {}

    def _shape(self, inst: ObjectInstance):
        if inst.name not in self._cache:
            sdf = load_npz(self.sdf_dir / f"{inst.name}.npz")
            mesh = load_mesh(inst.visual_path)
            self._cache[inst.name] = (sdf, mesh.vertices, mesh.faces)
        return self._cache[inst.name]

    def _pose(self, rng: np.random.Generator, inst: ObjectInstance, scale: np.ndarray) -> tuple:
        cfg = self.cfg
        centre = np.asarray(self.scene.cfg["table"]["center"], float)
        xy = centre + rng.uniform(-1, 1, 2) * cfg["position_jitter"]
        upright = bool(rng.uniform() < cfg["upright_fraction"])
        lo, hi = (np.asarray(b) * scale for b in inst.meta["bounds"])
        if upright:
            R = yaw_rotation(rng.uniform(0, 2 * np.pi))
            z = self.scene.table_top
        else:
            R = random_rotation(rng)
            corners = np.array([[x, y, w] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                                for w in (lo[2], hi[2])]) @ R.T
            z = self.scene.table_top + 0.005 - corners[:, 2].min() + rng.uniform(0, 0.1)
        pose = make_pose(R, (xy[0], xy[1], z))
        return pose, upright, transform_points(pose, ((lo + hi) / 2)[None])[0]

    def make(self, rng: np.random.Generator) -> dict[str, np.ndarray]:
        cfg, sizes = self.cfg, self.sizes
        k = int(rng.integers(len(self.instances)))
        inst = self.instances[k]
        s = rng.uniform(*cfg["scale"])
        scale = np.full(3, s)
        anisotropic = bool(rng.uniform() < cfg["anisotropic_fraction"])
        if anisotropic:
            scale = s * rng.uniform(1 - cfg["anisotropic_spread"], 1 + cfg["anisotropic_spread"], 3)
        pose, upright, centre = self._pose(rng, inst, scale)
        body = self.scene.add_object(inst, pose, scale, fixed=True)
        try:
            for _ in range(5):
                n_cams = int(rng.integers(cfg["n_cameras"][0], cfg["n_cameras"][1] + 1))
                cams = random_cameras(rng, centre, n_cams, cfg["camera_distance"],
                                      cfg["camera_pitch_deg"], sizes["image_width"],
                                      sizes["image_height"])
                cloud = self.scene.observe(cams, [body], cfg["depth_noise_std"], rng)[body]
                if len(cloud) >= MIN_POINTS:
                    break
            else:
                raise RndfError(f"{inst.name}: fewer than {MIN_POINTS} points seen in 5 renderings")
        finally:
            self.scene.remove(body)
        n_pts = sizes["n_points"]
        cloud = cloud[rng.choice(len(cloud), n_pts, replace=len(cloud) < n_pts)]

        sdf, verts, faces = self._shape(inst)
        idx = rng.choice(len(sdf["points"]), sizes["n_query"], replace=False)
        local = sdf["points"][idx] / sdf["scale"] + sdf["centre"]   # canonical metres
        if anisotropic:
            dist = signed_distance(verts * scale, faces, local * scale)
        else:
            dist = sdf["sdf"][idx] / sdf["scale"] * s
        query = transform_points(pose, local * scale)
        return {"points": cloud.astype(np.float32), "query": query.astype(np.float32),
                "sdf": dist.astype(np.float32), "pose": pose.astype(np.float32),
                "scale": scale.astype(np.float32), "instance": np.int32(k),
                "n_cameras": np.int32(n_cams), "upright": np.bool_(upright)}


_WORKER: SampleMaker | None = None


def _init_worker(*args) -> None:
    global _WORKER
    _WORKER = SampleMaker(*args)


def _make_shard(task: tuple[int, int, str, int, str]) -> dict[str, np.ndarray]:
    start, stop, category, seed, split = task
    samples = [_WORKER.make(rng_for(seed, "ndf_data", category, split, i)) for i in range(start, stop)]
    return {key: np.stack([smp[key] for smp in samples]) for key in samples[0]}


def make_ndf_samples(category: str, objects_dir: str | Path, sdf_dir: str | Path,
                     out_dir: str | Path, scene_cfg: Mapping, cfg: Mapping, sizes: Mapping,
                     seed: int, n_workers: int = 1) -> dict:
    """Write `out_dir/<category>/{train,val}_<k>.npz` shards and `manifest.json` (the val shards
    from the val instances: the NDF's validation during training)."""
    objects_dir, sdf_dir = Path(objects_dir) / category, Path(sdf_dir) / category
    ensure_dir(out_dir)
    shards = []
    counts = {"train": int(sizes["n_samples"]), "val": int(sizes["n_val_samples"])}
    with atomic_dir(Path(out_dir) / category) as tmp:
        for split, n in counts.items():
            if n == 0:
                continue
            instances = list_instances(objects_dir, split)
            size = int(sizes["shard_size"])
            tasks = [(a, min(a + size, n), category, seed, split) for a in range(0, n, size)]
            init = (instances, sdf_dir, scene_cfg, cfg, sizes)
            if n_workers > 1:
                with mp.get_context("spawn").Pool(n_workers, _init_worker, init) as pool:
                    results = pool.imap(_make_shard, tasks)
                    shards += _write_shards(tmp, split, results, instances)
            else:
                _init_worker(*init)
                shards += _write_shards(tmp, split, map(_make_shard, tasks), instances)
                _WORKER.scene.close()
        manifest = {
            "category": category, "counts": counts, "seed": seed, "sizes": dict(sizes),
            "randomisation": dict(cfg), "shards": shards,
            "objects_manifest_sha256": sha256_file(objects_dir / "manifest.json"),
            "sdf_manifest_sha256": sha256_file(sdf_dir / "manifest.json"),
            "content_sha256": _combined_hash(shards),
        }
        write_json(tmp / "manifest.json", manifest)
    return manifest


def _write_shards(tmp: Path, split: str, results, instances) -> list[dict]:
    out = []
    for k, arrays in enumerate(results):
        name = f"{split}_{k:04d}.npz"
        write_npz(tmp / name, arrays)
        out.append({"file": name, "split": split, "n": int(len(arrays["sdf"])),
                    "instances": [instances[i].name for i in arrays["instance"]],
                    "sha256": sha256_file(tmp / name)})
    return out


def _combined_hash(shards: list[dict]) -> str:
    import hashlib

    h = hashlib.sha256()
    for s in shards:
        h.update(f"{s['file']}:{s['sha256']}\n".encode())
    return h.hexdigest()
