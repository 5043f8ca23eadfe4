"""A task from its config: unknown relation kinds and placement checks are one-line errors."""

from __future__ import annotations

import pytest
import yaml

from rndf.errors import RndfError
from rndf.tasks.spec import TaskSpec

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


@pytest.mark.parametrize("key, value, message", [
    ("kind", "screw", "task bowl_in_container: relation.kind 'screw' is not one of hang, rest_on"),
    ("placement", "on_rim", "task bowl_in_container: success.placement 'on_rim' is not one of "
                            "peg_through_handle, within_rim, inside"),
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
