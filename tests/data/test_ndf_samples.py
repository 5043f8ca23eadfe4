"""NDF training samples: clouds on the posed, scaled surface; exact SDF labels; reproducible."""

from __future__ import annotations

import numpy as np
import pytest

from rndf.config_store import to_plain
from rndf.data.ndf_samples import make_ndf_samples
from rndf.data.sdf_samples import make_sdf_samples
from rndf.io import load_npz, sha256_tree
from rndf.objects.instance import list_instances
from rndf.objects.meshio import load_mesh
from rndf.sdf import signed_distance

SIZES = {"n_samples": 6, "n_val_samples": 2, "shard_size": 3, "n_points": 400, "n_query": 300,
         "image_width": 320, "image_height": 240}


@pytest.fixture(scope="module")
def sdf_dir(tmp_path_factory, objects_dir):
    out = tmp_path_factory.mktemp("sdf")
    for c in ("mug", "bottle"):
        make_sdf_samples(c, objects_dir, out, 4000, 0.5, (0.005, 0.02), seed=0)
    return out


@pytest.fixture(scope="module")
def rand_cfg(quick_cfg):
    cfg = to_plain(quick_cfg.ndf_data)
    cfg.pop("out_dir")
    return {**cfg, "depth_noise_std": 0.0, "anisotropic_fraction": 0.5}


def _make(objects_dir, sdf_dir, out, scene_cfg, rand_cfg, seed=0, n_workers=1, category="mug"):
    return make_ndf_samples(category, objects_dir, sdf_dir, out, scene_cfg, rand_cfg, SIZES, seed,
                            n_workers)


def test_samples_are_consistent_with_their_meshes(tmp_path, objects_dir, sdf_dir, scene_cfg, rand_cfg):
    manifest = _make(objects_dir, sdf_dir, tmp_path, scene_cfg, rand_cfg)
    assert manifest["counts"] == {"train": 6, "val": 2}
    assert [s["file"] for s in manifest["shards"]] == ["train_0000.npz", "train_0001.npz",
                                                       "val_0000.npz"]
    by_split = {s: {i.name: i for i in list_instances(objects_dir / "mug", s)} for s in ("train", "val")}
    for shard in manifest["shards"]:
        data = load_npz(tmp_path / "mug" / shard["file"])
        assert data["points"].shape == (shard["n"], 400, 3) and data["query"].shape == (shard["n"], 300, 3)
        for k, name in enumerate(shard["instances"]):
            inst = by_split[shard["split"]][name]   # val shards use val instances only
            mesh = load_mesh(inst.visual_path)
            pose, scale = data["pose"][k].astype(float), data["scale"][k].astype(float)
            to_local = lambda x: (x - pose[:3, 3]) @ pose[:3, :3]  # noqa: E731
            cloud_d = signed_distance(mesh.vertices * scale, mesh.faces, to_local(data["points"][k]))
            assert np.percentile(np.abs(cloud_d), 95) < 0.004, "cloud lies on the posed, scaled surface"
            q_d = signed_distance(mesh.vertices * scale, mesh.faces, to_local(data["query"][k]))
            assert np.abs(q_d - data["sdf"][k]).max() < 2e-4, "SDF labels in the same frame and scale"
            assert 1 <= data["n_cameras"][k] <= 4
    assert manifest["counts"]["train"] and (tmp_path / "mug" / "manifest.json").is_file()


def test_same_seed_same_bytes_regardless_of_workers(tmp_path, objects_dir, sdf_dir, scene_cfg, rand_cfg):
    a = _make(objects_dir, sdf_dir, tmp_path / "a", scene_cfg, rand_cfg)
    b = _make(objects_dir, sdf_dir, tmp_path / "b", scene_cfg, rand_cfg, n_workers=2)
    c = _make(objects_dir, sdf_dir, tmp_path / "c", scene_cfg, rand_cfg, seed=1)
    assert a["content_sha256"] == b["content_sha256"]
    assert sha256_tree(tmp_path / "a") == sha256_tree(tmp_path / "b")
    assert a["content_sha256"] != c["content_sha256"]


def test_missing_sdf_stage_is_a_clear_error(tmp_path, objects_dir, scene_cfg, rand_cfg):
    from rndf.errors import RndfError

    with pytest.raises(RndfError, match="run the stage that produces it first"):
        _make(objects_dir, tmp_path / "nosdf", tmp_path / "out", scene_cfg, rand_cfg)
    assert not (tmp_path / "out" / "mug").exists()
