"""The success check itself: the oracle relation passes; moved away, sunk or upside down fails."""

from __future__ import annotations

import numpy as np
import pytest

from rndf.errors import RndfError
from rndf.geometry import make_pose, yaw_rotation
from rndf.objects.instance import list_instances
from rndf.tasks import check_success, load_task
from rndf.tasks.oracle import oracle_relation

TASKS = ["mug_on_rack", "bowl_on_mug", "bottle_in_container"]


def _setup(task, objects_dir, scene, seed=0):
    spec = load_task(task)
    parent = list_instances(objects_dir / spec.parent)[0]
    child = list_instances(objects_dir / spec.child)[0]
    rng = np.random.default_rng(seed)
    parent_pose = make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (0.5, 0.0, scene.table_top))
    rel = oracle_relation(scene, parent, child, spec.relation, rng)
    return spec, parent, child, parent_pose, parent_pose @ rel


def _into_parent(spec, child_pose) -> np.ndarray:
    """World direction that pushes the child into the parent."""
    if spec.relation.kind == "rest_on":
        return np.array([0.0, 0.0, -1.0])
    return -child_pose[:3, 0]   # towards the mug's body: the peg goes into the cup wall


@pytest.mark.parametrize("task", TASKS)
def test_oracle_relation_passes(task, objects_dir, scene):
    spec, parent, child, pp, cp = _setup(task, objects_dir, scene)
    result = check_success(scene, parent, child, pp, cp, spec.success, relation=spec.relation)
    assert result.success, result.to_dict()


@pytest.mark.parametrize("task", TASKS)
def test_child_moved_away_fails_contact(task, objects_dir, scene):
    spec, parent, child, pp, cp = _setup(task, objects_dir, scene)
    lo, hi = (np.asarray(b) for b in parent.meta["bounds"])
    # clear of the parent's footprint by 5 cm, sideways
    shift = make_pose(None, (0.0, float(np.max(hi[:2] - lo[:2])) + 0.05, 0.0))
    result = check_success(scene, parent, child, pp, shift @ cp, spec.success, relation=spec.relation)
    assert not result.contact and not result.success


@pytest.mark.parametrize("task", TASKS)
def test_child_sunk_into_parent_fails_interpenetration(task, objects_dir, scene):
    spec, parent, child, pp, cp = _setup(task, objects_dir, scene)
    sunk = make_pose(None, 0.015 * _into_parent(spec, cp)) @ cp
    result = check_success(scene, parent, child, pp, sunk, spec.success, relation=spec.relation)
    assert not result.no_penetration and not result.success
    assert result.penetration_m > 0.005


@pytest.mark.parametrize("task", ["bowl_on_mug", "bottle_in_container"])
def test_upside_down_child_fails_orientation(task, objects_dir, scene):
    spec, parent, child, pp, cp = _setup(task, objects_dir, scene)
    lo, hi = (np.asarray(b) for b in child.meta["bounds"])
    centre = cp[:3, :3] @ ((lo + hi) / 2) + cp[:3, 3]
    flip = make_pose(None, centre + [0, 0, 0.15]) @ make_pose(np.diag([1.0, -1.0, -1.0])) \
        @ make_pose(None, -centre)
    result = check_success(scene, parent, child, pp, flip @ cp, spec.success, relation=spec.relation)
    assert not result.upright and not result.success
    assert result.upright_angle_deg > 60


def test_unknown_task_is_a_clear_error():
    with pytest.raises(RndfError, match="unknown task 'mug_on_shelf'.*bottle_in_container"):
        load_task("mug_on_shelf")


def test_local_registration_is_the_tasks_choice():
    """Where the task config turns the local registration on, evaluation and Relation.load follow it."""
    from tests.conftest import compose_config

    for name, on in (("bowl_on_mug", True), ("mug_on_rack", True), ("bottle_in_container", False)):
        assert load_task(name).local_registration is on
        assert compose_config("evaluate", [f"task={name}"]).eval.local_registration.enabled is on
