"""The release recipe (conf/release_phases.yaml) against the files it describes: each file of a
release checkpoint's init_from chain was trained with the config of its link's last phase (a warm restart
inside one file leaves no config of its own), for the steps that file records."""

from __future__ import annotations

from pathlib import Path

import pytest
from omegaconf import OmegaConf

from rndf.models.checkpoint import fine_tuning_start, read_checkpoint
from rndf.models.phases import plan_phases, trained_with
from rndf.models.train import planned_steps
from tests.conftest import compose_config

ROOT = Path(__file__).resolve().parents[2]
# the release file of each category
CHAIN_ENDS = {c: f"models/ndf_{c}.ckpt" for c in ("rack", "bottle", "bowl", "mug", "container")}


def _chain(path: str) -> list[dict]:
    """The checkpoints from scratch to `path`, following each file's start (init_from, by sha256)."""
    links, path = [], ROOT / path
    while path is not None:
        payload = read_checkpoint(path)
        links.insert(0, payload)
        path = fine_tuning_start(payload, ROOT)
        assert path is not None or "init_from_sha256" not in payload["metrics"], "a start is missing"
    return links


@pytest.mark.parametrize("category", sorted(CHAIN_ENDS))
def test_release_phases_are_how_the_chain_was_trained(category):
    plans = plan_phases(compose_config("train_ndf", [f"category={category}", "recipe=release"]))
    # a link of the chain: a scratch or init_from phase and the warm restarts after it
    last_of_link = [p for i, p in enumerate(plans) if i + 1 == len(plans) or plans[i + 1].start != "resume"]
    chain = _chain(CHAIN_ENDS[category])
    assert len(chain) == len(last_of_link), f"{category}: {len(chain)} files in the chain, {len(last_of_link)} links"
    for k, (plan, link) in enumerate(zip(last_of_link, chain)):
        mine = OmegaConf.to_container(plan.cfg, resolve=True)
        # stop_at_step (newer than most links) is checked through the steps each file records
        assert trained_with(link["config"], category, ignore=("stop_at_step",)) == \
            trained_with(mine, category, ignore=("stop_at_step",)), f"{category} link {k}"
        assert link["metrics"]["steps"] == planned_steps(mine, category), f"{category} link {k}"
    # the warm restarts inside a file: each phase ends later than the one it continues
    for before, after in zip(plans, plans[1:]):
        if after.start == "resume":
            ends = [planned_steps(OmegaConf.to_container(p.cfg, resolve=True), category) for p in (before, after)]
            assert ends[1] > ends[0], f"{category} phase {after.index}"
