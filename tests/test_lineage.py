"""Lineage walks: every link of a real chain matches; tampering, deletion and damage are reported."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from rndf.config_store import to_plain
from rndf.lineage import MISMATCH, MISSING, OK, walk
from tests.conftest import compose_config

REPO = Path(__file__).resolve().parents[1]
SIZES = {"n_samples": 4, "n_val_samples": 2, "shard_size": 2, "n_points": 300, "n_query": 300,
         "image_width": 160, "image_height": 120}


def _md5(path: Path) -> str:
    import hashlib

    return hashlib.md5(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def project(tmp_path_factory, objects_dir, quick_cfg, scene_cfg):
    """A project tree in the standard layout: objects -> sdf -> ndf_data -> checkpoint, an oracle
    evaluation and a dvc.lock recording the checkpoint, as the stages write them."""
    from rndf.evaluation.runner import evaluate
    from rndf.data.ndf_samples import make_ndf_samples
    from rndf.data.sdf_samples import make_sdf_samples
    from rndf.models.train import train

    root = tmp_path_factory.mktemp("project")
    data = root / "data"
    for c in ("mug", "bowl"):
        shutil.copytree(objects_dir / c, data / "objects" / c)
    make_sdf_samples("mug", data / "objects", data / "sdf", 3000, 0.5, (0.005, 0.02), seed=0)
    rand = to_plain(quick_cfg.ndf_data)
    rand.pop("out_dir")
    make_ndf_samples("mug", data / "objects", data / "sdf", data / "ndf_data", scene_cfg, rand, SIZES, seed=0)
    mp = pytest.MonkeyPatch()
    mp.chdir(root)
    try:
        train(compose_config("train_ndf", ["category=mug", "profile=quick", "model=tiny", "data_root=data",
                                           "run_dir=run", "profile.train_ndf.max_steps=2"]))
        evaluate(compose_config("evaluate", ["task=bowl_on_mug", "eval.method=oracle", "eval.n_trials=1",
                                             "data_root=data", "eval.out_dir=metrics/oracle"]))
    finally:
        mp.undo()
    ckpt = root / "models" / "ndf_mug.ckpt"
    lock = {"schema": "2.0", "stages": {"train_ndf@mug": {"cmd": "python -m pipelines.train_ndf", "outs": [
        {"path": "models/ndf_mug.ckpt", "hash": "md5", "md5": _md5(ckpt), "size": ckpt.stat().st_size}]}}}
    (root / "dvc.lock").write_text(yaml.safe_dump(lock))
    return root


def _copy(project: Path, tmp_path: Path) -> Path:
    work = tmp_path / "p"
    shutil.copytree(project, work)
    return work


def test_every_link_of_an_untouched_chain_matches(project):
    tree = walk("models/ndf_mug.metrics.json", root=project)
    assert tree.all_match(), tree.problems()
    ckpt = tree.children[0]
    assert ckpt.kind == "checkpoint" and ckpt.info["category"] == "mug"
    assert ("dvc.lock (train_ndf@mug)", OK) in ckpt.checks
    manifest = ckpt.children[0]
    assert manifest.path == "data/ndf_data/mug/manifest.json" and manifest.status == OK
    assert {Path(c.path).parts[1] for c in manifest.children} == {"objects", "sdf"}
    evaluation = walk("metrics/oracle/metrics.json", root=project)
    assert evaluation.all_match(), evaluation.problems()
    assert {c.path for c in evaluation.children} == {"data/objects/mug/manifest.json",
                                                     "data/objects/bowl/manifest.json"}


def test_a_changed_checkpoint_byte_is_a_mismatch(project, tmp_path):
    work = _copy(project, tmp_path)
    ckpt = work / "models" / "ndf_mug.ckpt"
    raw = bytearray(ckpt.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    ckpt.write_bytes(bytes(raw))
    tree = walk("models/ndf_mug.metrics.json", root=work)
    assert not tree.all_match()
    assert any("models/ndf_mug.ckpt: dvc.lock (train_ndf@mug): MISMATCH" in p for p in tree.problems())
    proc = subprocess.run([sys.executable, "-m", "pipelines.lineage", "models/ndf_mug.metrics.json"],
                          cwd=work, capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(REPO), "PATH": ""})
    assert proc.returncode == 1 and "MISMATCH" in proc.stdout, proc.stderr


def test_changed_data_and_deleted_sources_are_reported(project, tmp_path):
    work = _copy(project, tmp_path)
    shard = sorted((work / "data" / "ndf_data" / "mug").glob("train_*.npz"))[0]
    shard.write_bytes(shard.read_bytes() + b"x")
    (work / "data" / "sdf" / "mug" / "manifest.json").unlink()
    obj = sorted((work / "data" / "objects" / "bowl").glob("*.obj"))[0]
    obj.write_text(obj.read_text() + "\n# edited\n")
    problems = walk("models/ndf_mug.metrics.json", root=work).problems()
    assert any(shard.name in p and MISMATCH in p for p in problems)
    assert any(p == f"data/sdf/mug/manifest.json: {MISSING}" for p in problems)
    evaluation = walk("metrics/oracle/metrics.json", root=work)
    assert "data/objects/bowl/manifest.json: directory content: MISMATCH" in evaluation.problems()
    proc = subprocess.run([sys.executable, "-m", "pipelines.lineage", "metrics/none.json"], cwd=work,
                          capture_output=True, text=True, timeout=120, env={"PYTHONPATH": str(REPO), "PATH": ""})
    assert proc.returncode == 2 and "metrics/none.json does not exist" in proc.stderr
