"""The release recipe (release_phases in conf/config.yaml) against the files it describes: each
fine-tuning link of a committed checkpoint's chain was trained with the config its phases compose."""

from __future__ import annotations

from pathlib import Path

import pytest

from rndf.models.checkpoint import fine_tuning_start, read_checkpoint
from rndf.models.ndf import NDFConfig
from rndf.models.phases import plan_phases
from tests.conftest import compose_config

ROOT = Path(__file__).resolve().parents[2]
# the release file of each category
CHAIN_ENDS = {"rack": "models/ndf_rack.ckpt", "bottle": "models/ndf_bottle.ckpt",
              "bowl": "models/ndf_bowl.ckpt", "mug": "models/ndf_mug.ckpt",
              "container": "models/ndf_container.ckpt"}
# what does not change the weights (time caps, logging, snapshots)
RUNTIME = {"max_minutes", "snapshot_every", "checkpoint_every", "val_every", "val_batches", "log_every",
           "stop_at_step"}   # (stop_at_step: checked against the steps each file records)
# train_ndf options added after some links were trained, at the values those links ran with
LATER_DEFAULTS = {"view_weight": 0.0, "view_keep": [0.5, 0.85], "part_weight": 0.0,
                  "part_clip": 1.5}


def _chain(path: str) -> list[dict]:
    """The checkpoints from scratch to `path`, following each file's start (init_from, by sha256)."""
    links, path = [], ROOT / path
    while path is not None:
        payload = read_checkpoint(path)
        links.insert(0, payload)
        path = fine_tuning_start(payload, ROOT)
        assert path is not None or "init_from_sha256" not in payload["metrics"], "a start is missing"
    return links


def _trained_with(cfg: dict, category: str) -> dict:
    tc = {k: v for k, v in {**LATER_DEFAULTS, **cfg["profile"]["train_ndf"]}.items() if k not in RUNTIME}
    out = {"model": NDFConfig.from_dict(cfg["model"]).to_dict(), "train_ndf": tc, "seed": cfg["seed"],
           "scale": cfg["train_steps_scale"][category], "symmetry": cfg["canonical_symmetry"][category]}
    if tc["part_weight"] > 0:
        out["part_frames"] = cfg["part_frames"][category]
    return out


@pytest.mark.parametrize("category", sorted(CHAIN_ENDS))
def test_release_phases_are_how_the_chain_was_trained(category):
    from omegaconf import OmegaConf

    cfg = compose_config("train_ndf", [f"category={category}", "recipe=release"])
    plans = plan_phases(cfg)
    # a link of the chain: a scratch or init_from phase and the warm restarts after it
    last_of_link = [p for i, p in enumerate(plans) if i + 1 == len(plans) or plans[i + 1].start != "resume"]
    chain = _chain(CHAIN_ENDS[category])
    assert len(chain) == len(last_of_link), f"{category}: {len(chain)} files in the chain, {len(last_of_link)} links"
    for k, (plan, link) in enumerate(zip(last_of_link, chain)):
        mine = OmegaConf.to_container(plan.cfg, resolve=True)
        assert _trained_with(link["config"], category) == _trained_with(mine, category), f"{category} link {k}"
        tc = mine["profile"]["train_ndf"]
        planned = int(round(tc["max_steps"] * mine["train_steps_scale"][category]))
        stop = tc.get("stop_at_step")
        assert link["metrics"]["steps"] == (planned if stop is None else stop), f"{category} link {k}"
