"""Shared fixtures: configs composed from conf/, and a small procedural object world."""

from __future__ import annotations

from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from rndf import CATEGORIES
from rndf.config_store import to_plain

REPO = Path(__file__).resolve().parents[1]
CONF = REPO / "conf"


def compose_config(name: str = "config", overrides: list[str] | None = None):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name=name, overrides=overrides or [])


@pytest.fixture(scope="session")
def quick_cfg():
    return compose_config("config", ["profile=quick"])


@pytest.fixture(scope="session")
def scene_cfg(quick_cfg):
    return to_plain(quick_cfg.scene)


@pytest.fixture(scope="session")
def ranges():
    return {c: OmegaConf.load(CONF / "category" / f"{c}.yaml").generator for c in CATEGORIES}


@pytest.fixture(scope="session")
def widened_ranges(ranges):
    """The train and val splits' ranges (conf/category/<c>.yaml `widened` over `generator`)."""
    return {c: {**ranges[c], **OmegaConf.load(CONF / "category" / f"{c}.yaml").widened} for c in CATEGORIES}


@pytest.fixture(scope="session")
def objects_dir(tmp_path_factory, ranges):
    """Four instances per category (2 train, 1 val, 1 test), seed 0."""
    from rndf.objects.dataset import make_procedural

    root = tmp_path_factory.mktemp("objects")
    for c in CATEGORIES:
        make_procedural(c, ranges[c], root, {"train": 2, "val": 1, "test": 1}, seed=0, visual_segments=48, collision_segments=16)
    return root


@pytest.fixture(scope="module")
def scene(scene_cfg):
    """A PyBullet scene with the table, one per test module."""
    from rndf.sim import Scene

    with Scene(scene_cfg) as s:
        yield s


def bowl_on_mug_demos_and_ndfs(tmp_path, objects_dir, scene_cfg, ndf_cfg):
    """Two bowl_on_mug demos under tmp_path/demos and untrained NDFs of `ndf_cfg` (an NDFConfig) at
    tmp_path/ndf_mug.ckpt and ndf_bowl.ckpt, each with a data manifest of its own: what a
    trainer of a relation's learned files reads."""
    import torch

    from rndf.demos.make import make_demos
    from rndf.io import sha256_file
    from rndf.models import NDF
    from rndf.models.checkpoint import save_ndf
    from rndf.objects.instance import list_instances
    from rndf.tasks import load_task

    make_demos(load_task("bowl_on_mug"), list_instances(objects_dir / "mug"), list_instances(objects_dir / "bowl"),
               scene_cfg, 2, 1, tmp_path / "demos", {})
    torch.manual_seed(0)
    for cat in ("mug", "bowl"):
        data = tmp_path / "ndf_data" / cat
        data.mkdir(parents=True)
        (data / "manifest.json").write_text(f'{{"category": "{cat}"}}')
        save_ndf(tmp_path / f"ndf_{cat}.ckpt", NDF(ndf_cfg, cat), {"data_dir": str(data)},
                 sha256_file(data / "manifest.json"), {})
