"""The placement criterion: held the way the task means, not merely held by the parent."""

from __future__ import annotations

import numpy as np
import pytest

from rndf.errors import RndfError
from rndf.geometry import make_pose, yaw_rotation
from rndf.objects.instance import list_instances
from rndf.tasks import check_success, load_task
from rndf.tasks.oracle import oracle_relation
from rndf.tasks.placement import check_placement, rim_radius

HANG = load_task("mug_on_rack")


def _held_by_old_rule(result) -> bool:
    return bool(result.contact and result.upright and result.no_penetration)


def _rack_and_mug(objects_dir, k: int = 2, j: int = 1):
    return list_instances(objects_dir / "rack")[k], list_instances(objects_dir / "mug")[j]


def test_mug_on_the_pole_top_is_held_but_not_hung(objects_dir, scene):
    """Upside down on the pole's top: touches only the rack and falls off it turned over, so the
    supplementary's criteria and the overlap limit pass it; the peg is nowhere near the handle."""
    rack, mug = _rack_and_mug(objects_dir)
    p = rack.meta["params"]
    top = p["base_thickness"] + p["pole_length"]
    hi = np.asarray(mug.meta["bounds"][1])
    pp = make_pose(None, (0.5, 0.0, scene.table_top))
    cp = pp @ make_pose(np.diag([1.0, -1.0, -1.0]), (0.0, 0.0, top + hi[2] + 0.001))
    result = check_success(scene, rack, mug, pp, cp, HANG.success, relation=HANG.relation)
    assert _held_by_old_rule(result) and result.spec_success
    assert not result.in_place and not result.success
    assert result.placement["peg_crosses_handle_plane"] is False or not result.placement["handle_encloses_peg"]


def test_mug_on_the_base_plate_is_held_but_not_hung(objects_dir, scene):
    rack, mug = _rack_and_mug(objects_dir)
    p = rack.meta["params"]
    lo, hi = (np.asarray(b) for b in mug.meta["bounds"])
    x = -(p["pole_radius"] + (hi[0] - lo[0]) / 2 + 0.003)    # beside the pole, away from the peg
    pp = make_pose(None, (0.5, 0.0, scene.table_top))
    cp = pp @ make_pose(None, (x - (lo[0] + hi[0]) / 2, 0.0, p["base_thickness"] + 0.001))
    result = check_success(scene, rack, mug, pp, cp, HANG.success, relation=HANG.relation)
    assert _held_by_old_rule(result), "the case the old rule let through"
    assert not result.in_place and not result.success


@pytest.mark.parametrize("task", ["mug_on_rack", "bowl_on_mug", "bottle_in_container"])
def test_oracle_placements_are_in_place(task, objects_dir, scene):
    spec = load_task(task)
    for k, (parent, child) in enumerate(zip(list_instances(objects_dir / spec.parent),
                                            list_instances(objects_dir / spec.child))):
        rng = np.random.default_rng(k)
        pp = make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (0.5, 0.0, scene.table_top))
        cp = pp @ oracle_relation(scene, parent, child, spec.relation, rng)
        result = check_success(scene, parent, child, pp, cp, spec.success, relation=spec.relation)
        assert result.in_place and result.success, (parent.name, child.name, result.placement)
        assert np.allclose(result.placed_child_pose, cp)


def test_bowl_on_the_handle_is_not_on_the_rim(objects_dir, scene):
    spec = load_task("bowl_on_mug")
    mug, bowl = list_instances(objects_dir / "mug")[0], list_instances(objects_dir / "bowl")[0]
    p = mug.meta["params"]
    handle, _ = mug.frame("handle")
    top = p["handle_z"] + p["handle_half_height"] + p["handle_radius"]
    pp = make_pose(yaw_rotation(0.3), (0.5, 0.0, scene.table_top))
    on_handle = pp @ make_pose(None, (handle[0] + p["handle_hole_width"] / 2, 0.0, top + 0.001))
    placed = check_placement("within_rim", spec.relation, mug, bowl, pp, on_handle)
    assert not placed.in_place and placed.detail["child_off_axis_m"] > placed.detail["rim_radius_m"]
    result = check_success(scene, mug, bowl, pp, on_handle, spec.success, relation=spec.relation)
    assert not result.success and not result.in_place
    assert rim_radius(mug, "rim") == pytest.approx(p["radius_top"], rel=0.02)


def test_bottle_on_the_container_wall_is_not_inside(objects_dir):
    spec = load_task("bottle_in_container")
    box, bottle = list_instances(objects_dir / "container")[0], list_instances(objects_dir / "bottle")[0]
    p = box.meta["params"]
    pp = make_pose(None, (0.5, 0.0, 1.0))
    inside = pp @ make_pose(None, (0.0, 0.0, p["floor"] + 0.001))
    on_wall = pp @ make_pose(None, (p["length"] / 2 - p["wall"] / 2, 0.0, p["wall_height"] + 0.001))
    beside = pp @ make_pose(None, (p["length"] / 2 + 0.05, 0.0, 0.0))
    assert check_placement("inside", spec.relation, box, bottle, pp, inside).in_place
    assert not check_placement("inside", spec.relation, box, bottle, pp, on_wall).in_place
    assert not check_placement("inside", spec.relation, box, bottle, pp, beside).in_place


def test_a_placement_check_needs_the_relation_and_a_known_name(objects_dir, scene):
    rack, mug = _rack_and_mug(objects_dir)
    pose = make_pose(None, (0.5, 0.0, 1.0))
    with pytest.raises(RndfError, match="needs the task's relation frames"):
        check_success(scene, rack, mug, pose, pose, HANG.success)
    with pytest.raises(RndfError, match="success.placement 'on_peg' is not one of"):
        check_placement("on_peg", HANG.relation, rack, mug, pose, pose)


@pytest.mark.slow      # ~1 min: CoACD at the importer's default settings on a repaired mesh
def test_an_artist_made_mug_hangs_by_its_imported_handle_frame(tmp_path, objects_dir, scene):
    """pybullet_data's mug (an open, single-sided artist mesh the importer solidifies): its handle
    frame from the importer's heuristic puts the oracle's hang through the hole on every rack, and
    the placement criterion, from that frame and the mesh, passes it."""
    import shutil

    import pybullet_data

    from rndf.objects.importer import import_directory

    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(f"{pybullet_data.getDataPath()}/objects/mug.obj", src / "mug.obj")
    import_directory("mug", src, tmp_path / "out", mesh_scale=1.0, test_fraction=0.0)   # conf/config.yaml's CoACD
    (mug,) = list_instances(tmp_path / "out" / "mug")
    assert mug.meta["params"]["repaired"]
    for k, rack in enumerate(list_instances(objects_dir / "rack")):
        rng = np.random.default_rng(k)
        pp = make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (0.5, 0.0, scene.table_top))
        cp = pp @ oracle_relation(scene, rack, mug, HANG.relation, rng)
        result = check_success(scene, rack, mug, pp, cp, HANG.success, relation=HANG.relation)
        assert result.success and result.placement["handle_to_peg_m"] < 0.01, (rack.name, result.placement)


def _multi_rack(tmp_path, **ranges):
    from omegaconf import OmegaConf

    from rndf.objects.dataset import make_procedural

    base = OmegaConf.to_container(OmegaConf.load("conf/category/multi_rack.yaml").generator)
    make_procedural("multi_rack", {**base, **ranges}, tmp_path, {"train": 1}, seed=0)
    return list_instances(tmp_path / "multi_rack")[0]


def test_a_mug_on_any_peg_of_a_multi_peg_rack_passes_and_one_touching_two_pegs_fails(tmp_path, objects_dir,
                                                                                    scene):
    from dataclasses import replace

    from rndf.tasks.placement import peg_frames

    spec = load_task("mug_on_multi_rack")
    mug = list_instances(objects_dir / "mug")[1]
    rack = _multi_rack(tmp_path / "spread", n_pegs=[3, 3])
    assert peg_frames(spec.relation, rack) == [("peg_base", "peg_tip"), ("peg_base_1", "peg_tip_1"),
                                               ("peg_base_2", "peg_tip_2")]
    pp = make_pose(yaw_rotation(0.7), (0.5, 0.0, scene.table_top))
    for k in (1, 2):     # the demos' relation on another peg than theirs
        on_k = replace(spec.relation, parent_base_frame=f"peg_base_{k}", parent_frame=f"peg_tip_{k}")
        cp = pp @ oracle_relation(scene, rack, mug, on_k, np.random.default_rng(k))
        result = check_success(scene, rack, mug, pp, cp, spec.success, relation=spec.relation)
        assert result.success and result.placement["peg"] == k, result.placement
        assert result.placement["other_pegs_touched"] == [] and result.placement["other_peg_gap_m"] > 0.001
    # which peg each candidate placement hangs the mug on, as the evaluation records it
    from rndf.evaluation.relational import TrialSetup, candidate_pegs

    cp0 = make_pose(None, (0.5, 0.3, scene.table_top + 0.1))
    setup = TrialSetup(rack, mug, pp, cp0, pp)
    on = [pp @ oracle_relation(scene, rack, mug, replace(spec.relation, parent_base_frame=f"peg_base{sfx}",
                                                          parent_frame=f"peg_tip{sfx}"), np.random.default_rng(0))
          for sfx in ("_2", "", "_1")]
    away = make_pose(None, (0.0, 0.0, 0.3)) @ on[0]
    assert candidate_pegs(spec, setup, [T @ np.linalg.inv(cp0) for T in (*on, away)]) == [2, 0, 1, None]
    # two pegs 10 degrees apart at one height: the mug hung on the first also lies on the second
    close = _multi_rack(tmp_path / "close", n_pegs=[2, 2], peg_height=[0.6, 0.6],
                        peg_azimuth_jitter_deg=[-170.0, -170.0])
    cp = pp @ oracle_relation(scene, close, mug, spec.relation, np.random.default_rng(0))
    alone = check_placement("peg_through_handle", spec.relation, close, mug, pp, cp)
    both = check_placement("on_one_peg", spec.relation, close, mug, pp, cp)
    assert alone.in_place, "hung on the first peg"
    assert not both.in_place and both.detail["other_pegs_touched"] == [1], both.detail


def test_a_rack_without_peg_params_fails_a_missed_hang_without_an_error(objects_dir, scene):
    """An imported rack has no params.peg_radius: a mug that hangs on no peg is a failure, not an error."""
    from dataclasses import replace

    rack, mug = _rack_and_mug(objects_dir)
    imported = replace(rack, meta={**rack.meta, "params": {"scaled_by": 1.0}})
    pp = make_pose(None, (0.5, 0.0, scene.table_top))
    away = make_pose(None, (0.9, 0.4, scene.table_top + 0.2))
    assert not check_placement("on_one_peg", HANG.relation, imported, mug, pp, away).in_place
