"""A task added by configuration alone: its YAML file in a config directory of its own, found
through Hydra's search path, runs from demos to an evaluation; unknown names in a task config are
one-line errors."""

from __future__ import annotations

import json

import pytest
import yaml

from rndf.errors import RndfError
from rndf.tasks.spec import TaskSpec
from tests.conftest import REPO, compose_config

# the bowl's bottom dropped onto the container's floor; success asks for it upright and inside the walls
BOWL_IN_CONTAINER = """\
name: bowl_in_container
parent: {category: container, mesh_dir: null}
child: {category: bowl, mesh_dir: null}
relation: {kind: rest_on, parent_frame: floor, child_frame: bottom, clearance: 0.001}
success: {settle_steps: 480, flip_steps: 240, upright_deg: 15.0, contact_margin: 0.002, lift: 0.3, placement: inside}
targets: {alignment: keypoints, rounds: 0}
local_registration: false
"""


def test_a_task_from_config_alone_runs_from_demos_to_evaluation(tmp_path, objects_dir):
    from pipelines.build_targets import build
    from pipelines.evaluate import evaluate
    from pipelines.make_demos import make_demos

    assert not (REPO / "conf" / "task" / "bowl_in_container.yaml").exists()
    (tmp_path / "conf" / "task").mkdir(parents=True)
    (tmp_path / "conf" / "task" / "bowl_in_container.yaml").write_text(BOWL_IN_CONTAINER)

    def cfg(stage, *overrides):
        return compose_config(stage, [f"hydra.searchpath=[file://{tmp_path / 'conf'}]", "task=bowl_in_container",
                                      "profile=quick", *overrides])

    demos, targets = tmp_path / "demos", tmp_path / "targets.pt"
    models = REPO / "models"
    assert len(make_demos(cfg("make_demos", f"objects_dir={objects_dir}", "n_demos=2", f"out_dir={demos}"))) == 2
    build(cfg("build_targets", f"demos_dir={demos}", f"out_path={targets}", "threads=1",
              f"parent_checkpoint={models / 'ndf_container.ckpt'}", f"child_checkpoint={models / 'ndf_bowl.ckpt'}"))
    metrics = {}
    for method in ("oracle", "rndf"):
        out = tmp_path / method
        evaluate(cfg("evaluate", f"method={method}", f"objects_dir={objects_dir}", "eval.n_trials=2",
                     f"eval.out_dir={out}", f"eval.targets={targets}", "eval.threads=1",
                     f"eval.parent_checkpoint={models / 'ndf_container.ckpt'}",
                     f"eval.child_checkpoint={models / 'ndf_bowl.ckpt'}"))
        m = metrics[method] = json.loads((out / "metrics.json").read_text())
        assert (m["task"], m["method"], m["n_trials"], m["errors"]) == ("bowl_in_container", method, 2, 0)
    assert metrics["oracle"]["success_rate"] == 1.0


@pytest.mark.parametrize("key, value, message", [
    ("kind", "screw", "task bowl_in_container: relation.kind 'screw' is not one of hang, rest_on"),
    ("placement", "on_rim", "task bowl_in_container: success.placement 'on_rim' is not one of "
                            "peg_through_handle, on_one_peg, within_rim, inside"),
])
def test_an_unknown_relation_kind_or_placement_is_a_one_line_error(key, value, message):
    cfg = yaml.safe_load(BOWL_IN_CONTAINER)
    (cfg["relation"] if key == "kind" else cfg["success"])[key] = value
    with pytest.raises(RndfError) as err:
        TaskSpec.from_config(cfg)
    assert str(err.value) == message


def test_a_relation_kind_needs_its_own_fields():
    cfg = yaml.safe_load(BOWL_IN_CONTAINER)
    cfg["relation"]["kind"] = "hang"
    with pytest.raises(RndfError, match="relation.kind=hang needs relation.parent_base_frame"):
        TaskSpec.from_config(cfg)
