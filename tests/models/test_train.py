"""train(cfg) end to end on a tiny dataset: release file, provenance, resume after a stop."""

from __future__ import annotations

import subprocess
import sys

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


def _cfg(tmp_path, data_dir, max_steps):
    return compose_config("train_ndf", [
        "category=mug", "profile=quick", "model=tiny", f"data_dir={data_dir}",
        f"run_dir={tmp_path}/run", f"release_path={tmp_path}/ndf_mug.ckpt",
        f"profile.train_ndf.max_steps={max_steps}", "profile.train_ndf.checkpoint_every=5"])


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


def test_lineage_prints_the_embedded_provenance(tmp_path, ndf_data):
    train(_cfg(tmp_path, ndf_data, 3))
    out = subprocess.run([sys.executable, "-m", "pipelines.lineage", str(tmp_path / "ndf_mug.ckpt")],
                         capture_output=True, text=True, check=True).stdout
    assert "category: mug" in out and "data manifest sha256: " in out and "git revision: " in out
    bad = subprocess.run([sys.executable, "-m", "pipelines.lineage", str(tmp_path / "missing.ckpt")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "does not exist" in bad.stderr
