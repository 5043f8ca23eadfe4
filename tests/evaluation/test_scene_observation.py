"""eval.observation=scene: the whole scene's depth with distractors, segmented and the roles told
apart without the simulator's labels; the trial's set-up is the one the segmented trials have."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rndf.errors import RndfError
from tests.conftest import compose_config

REPO = Path(__file__).resolve().parents[2]


def _cfg(objects_dir, out, *extra):
    return compose_config("evaluate", ["task=bowl_on_mug", "method=oracle", f"objects_dir={objects_dir}",
                                       "eval.n_trials=2", f"eval.out_dir={out}", "eval.threads=1", *extra])


def test_a_cluttered_scene_is_segmented_into_its_objects_and_the_roles_found(tmp_path, objects_dir):
    from rndf.evaluation.runner import evaluate

    evaluate(_cfg(objects_dir, tmp_path / "plain"))
    m = evaluate(_cfg(objects_dir, tmp_path / "scene", "eval.observation=scene", "eval.distractors=2"))
    assert m["errors"] == 0 and m["success_rate"] == 1.0
    plain, scene = ([json.loads(line) for line in (tmp_path / d / "trials.jsonl").read_text().splitlines()]
                    for d in ("plain", "scene"))
    for a, b in zip(plain, scene):
        # the same instances and poses; the distractors stand apart on the table
        assert (a["parent"], a["child"], a["parent_pose"], a["child_pose"]) == \
            (b["parent"], b["child"], b["parent_pose"], b["child_pose"])
        assert a["steps"]["segmentation"] is None
        seg = b["steps"]["segmentation"]
        # four objects: a distractor's walls or base may come apart, the roles' own objects stay whole
        assert seg["n_clusters"] >= 4 and len(seg["distractors"]) == 2 and seg["correct"]
        for role in ("parent", "child"):
            assert seg[f"{role}_precision"] > 0.95 and seg[f"{role}_recall"] > 0.8, (role, seg)


def test_distractors_need_an_unsegmented_scene(tmp_path, objects_dir):
    from rndf.evaluation.runner import evaluate

    with pytest.raises(RndfError, match="eval.distractors > 0 needs eval.observation=scene"):
        evaluate(_cfg(objects_dir, tmp_path / "x", "eval.distractors=1"))
    with pytest.raises(RndfError, match="eval.observation must be one of segmented, scene, not 'fused'"):
        evaluate(_cfg(objects_dir, tmp_path / "y", "eval.observation=fused"))


def test_a_wrong_role_fails_as_segmentation():
    from rndf.evaluation.failures import failure_mode
    from rndf.evaluation.records import Judgement

    assert failure_mode(Judgement(), None, {"correct": False}) == "segmentation"
    assert failure_mode(Judgement(), None, {"correct": True}) == "no_penetration"
    assert failure_mode(Judgement(success=True), None, {"correct": False}) is None


def test_a_child_that_settles_on_a_distractor_fails_no_distractor_contact(scene, objects_dir):
    from rndf.evaluation.failures import failure_mode
    from rndf.evaluation.records import Judgement
    from rndf.geometry import make_pose
    from rndf.objects.instance import list_instances
    from rndf.tasks import load_task
    from rndf.tasks.success import check_success

    task = load_task("bowl_on_mug")
    mug, bowl, container = (list_instances(objects_dir / c, "val")[0] for c in ("mug", "bowl", "container"))
    x0, y0 = scene.cfg["table"]["center"]
    top = scene.table_top
    mug_pose = make_pose(None, (x0, y0 - 0.1, top))
    # the bowl released into a container standing beside the mug: it settles there
    box_pose = make_pose(None, (x0 + 0.25, y0 + 0.1, top))
    floor = container.frame("floor")[0][2]
    bowl_pose = make_pose(None, (x0 + 0.25, y0 + 0.1, top + floor + 0.005))
    alone = check_success(scene, mug, bowl, mug_pose, bowl_pose, task.success, relation=task.relation)
    boxed = check_success(scene, mug, bowl, mug_pose, bowl_pose, task.success, relation=task.relation,
                          obstacles=[(container, box_pose)])
    assert alone.no_distractor_contact and alone.touched_distractors == 0
    assert not boxed.no_distractor_contact and boxed.touched_distractors == 1 and not boxed.success
    judged = Judgement.from_result(boxed)
    assert judged.no_distractor_contact is False and failure_mode(judged) in ("contact", "in_place")
