"""train(cfg) end to end on a tiny dataset: release file, provenance, resume after a stop."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rndf.data.ndf_samples import make_ndf_samples
from rndf.data.sdf_samples import make_sdf_samples
from rndf.io import sha256_file
from rndf.models import load_ndf
from rndf.models.train import train
from tests.conftest import compose_config

SIZES = {"n_samples": 8, "n_test_samples": 4, "shard_size": 4, "n_points": 300, "n_query": 300,
         "image_width": 160, "image_height": 120}


@pytest.fixture(scope="module")
def ndf_data(tmp_path_factory, objects_dir, quick_cfg, scene_cfg):
    from omegaconf import OmegaConf

    root = tmp_path_factory.mktemp("ndf")
    make_sdf_samples("mug", objects_dir, root / "sdf", 4000, 0.5, (0.005, 0.02), seed=0)
    rand = OmegaConf.to_container(quick_cfg.ndf_data, resolve=True)
    rand.pop("out_dir")
    make_ndf_samples("mug", objects_dir, root / "sdf", root / "ndf", scene_cfg, rand, SIZES, seed=0)
    return root / "ndf" / "mug"


def _cfg(tmp_path, data_dir, max_steps, extra=()):
    return compose_config("train_ndf", [
        "category=mug", "profile=quick", "model=tiny", f"data_dir={data_dir}",
        f"run_dir={tmp_path}/run", f"release_path={tmp_path}/ndf_mug.ckpt",
        f"profile.train_ndf.max_steps={max_steps}", "profile.train_ndf.checkpoint_every=5",
        "train_steps_scale.mug=1.0", *extra])


def test_canonical_targets_put_the_solid_in_the_unit_box(ndf_data, objects_dir):
    from rndf.data.ndf_dataset import NDFShards
    from rndf.io import load_npz

    ds = NDFShards(ndf_data, "train", 300, 300, objects_dir=objects_dir / "mug", symmetry="none")
    # the object frame: up and heading are the pose's z and x columns, the centre inside the cloud's box
    pose = load_npz(ndf_data / "train_0000.npz")["pose"][0]
    assert np.allclose(ds.frame[0][:, 0], pose[:3, 2], atol=1e-6)
    assert np.allclose(ds.frame[0][:, 1], pose[:3, 0], atol=1e-6)
    pts = ds.points[0]
    assert (ds.frame[0][:, 2] > pts.min(0) - 0.03).all() and (ds.frame[0][:, 2] < pts.max(0) + 0.03).all()
    inside = ds.sdf < 0
    assert inside.sum() > 50
    assert abs(ds.canonical[inside]).max() <= 1.0 + 1e-3
    assert abs(ds.canonical[~inside]).max() > 1.2   # queries also reach beyond the object
    axial = NDFShards(ndf_data, "train", 300, 300, objects_dir=objects_dir / "mug", symmetry="axial")
    assert (axial.canonical[..., 2] == 0).all() and (axial.canonical[..., 0] >= 0).all()
    assert abs(axial.canonical[..., 1] - ds.canonical[..., 2]).max() < 1e-6


def test_canonical_and_frame_losses_train_heads_and_need_the_objects(tmp_path, ndf_data, objects_dir):
    from rndf.errors import RndfError

    extra = ["model.canonical_head=true", "model.pooling=attention",
             "profile.train_ndf.canonical_weight=0.5", f"objects.out_dir={objects_dir}"]
    frame = ["model.frame_head=true", "profile.train_ndf.frame_weight=1.0"]
    metrics = train(_cfg(tmp_path, ndf_data, 4, [*extra, *frame]))
    assert metrics["val/canonical_err"] > 0 and metrics["val/frame_err"] > 0
    ndf = load_ndf(tmp_path / "ndf_mug.ckpt")
    assert ndf.cfg.canonical_head and ndf.cfg.frame_head and ndf.cfg.pooling == "attention"
    with pytest.raises(RndfError, match="frame_head=true"):
        train(_cfg(tmp_path / "d", ndf_data, 2, [*extra, frame[1]]))
    with pytest.raises(RndfError, match="canonical_head=true"):
        train(_cfg(tmp_path / "b", ndf_data, 2, extra[1:]))
    with pytest.raises(RndfError, match="does not exist"):
        train(_cfg(tmp_path / "c", ndf_data, 2, [*extra[:3], f"objects.out_dir={tmp_path}/none"]))


def test_train_writes_a_small_auditable_release_and_resumes(tmp_path, ndf_data):
    first = train(_cfg(tmp_path, ndf_data, 10))
    assert first["steps"] == 10
    release = tmp_path / "ndf_mug.ckpt"
    assert release.stat().st_size < 10 * 2**20
    ndf = load_ndf(release, category="mug")
    assert ndf.metadata["data_manifest_sha256"] == sha256_file(ndf_data / "manifest.json")
    assert ndf.metadata["config"]["model"]["encoder_width"] == 16
    assert len(ndf.metadata["provenance"]["git_rev"]) in (7, 40) or \
        ndf.metadata["provenance"]["git_rev"] == "unknown"
    # a later run with a larger budget continues from the last checkpoint, not from scratch
    second = train(_cfg(tmp_path, ndf_data, 16))
    assert second["steps"] == 16
    # training time accumulates across the resume, and the release-format snapshot loads
    assert second["train_minutes"] > first["train_minutes"] > 0
    snapshot = load_ndf(tmp_path / "run" / "snapshots" / "ndf_step000015.ckpt", category="mug")
    assert snapshot.metadata["metrics"]["step"] == 15
    import csv

    rows = list(csv.DictReader(open(tmp_path / "run" / "logs" / "version_1" / "metrics.csv")))
    steps = [int(r["step"]) for r in rows if r.get("train/loss")]
    assert steps and min(steps) >= 10, f"the resumed run logged steps {steps}"
    latents = ndf.encode(torch.randn(2, 200, 3) * 0.05).latent
    assert (latents[0] - latents[1]).norm() > 0, "trained latents of different clouds differ"
    # a category's train_steps_scale lengthens its run (and its time cap) by that factor
    third = train(_cfg(tmp_path, ndf_data, 16, ["train_steps_scale.mug=1.5"]))
    assert third["steps"] == 24
