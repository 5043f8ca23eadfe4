"""Evaluation harness: the oracle method succeeds, same seed same outcomes, failures are records."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rndf.errors import RndfError
from rndf.evaluation.predictors import CallablePredictor, Prediction
from rndf.evaluation.records import Judgement, QueryFrames, StagePoses, StepRecords, TrialRecord
from rndf.evaluation.relational import run_trials, summarise
from rndf.objects.instance import list_instances
from rndf.tasks import load_task
from tests.conftest import compose_config


def _without_seconds(d):
    """A record's JSON without its timings (the one thing that differs between runs)."""
    if isinstance(d, dict):
        return {k: _without_seconds(v) for k, v in d.items() if "seconds" not in k}
    return d


def _oracle(task, scene_cfg):
    from rndf.evaluation.predictors import OraclePredictor

    return OraclePredictor(task, scene_cfg)


@pytest.mark.parametrize("mode", ["upright", "arbitrary", "both_arbitrary"])
def test_oracle_relation_succeeds_in_every_pose_mode(mode, objects_dir, scene_cfg):
    task = load_task("bowl_on_mug")
    parents, children = list_instances(objects_dir / "mug"), list_instances(objects_dir / "bowl")
    records = run_trials(task, mode, _oracle(task, scene_cfg), parents, children, scene_cfg, 3, seed=5)
    assert all(r.success for r in records), [r.error for r in records]
    m = summarise(records, task.name, mode, "oracle")
    assert m["success_rate"] == 1.0 and m["n_trials"] == 3 and m["rates"]["contact"] == 1.0


def test_same_seed_same_outcomes_and_failures_are_recorded(objects_dir, scene_cfg):
    task = load_task("bottle_in_container")
    parents, children = list_instances(objects_dir / "container"), list_instances(objects_dir / "bottle")

    def shifted(obs):
        if obs.seed % 2:
            raise RndfError("inference failed on purpose")
        T = np.eye(4)
        T[:3, 3] = obs.parent_points.mean(0) - obs.child_points.mean(0) + [0, 0, 0.3]   # drop it from above
        return T, {}

    a = run_trials(task, "upright", CallablePredictor(shifted), parents, children, scene_cfg, 4, seed=1)
    b = run_trials(task, "upright", CallablePredictor(shifted), parents, children, scene_cfg, 4, seed=1)
    assert [_without_seconds(r.to_json()) for r in a] == [_without_seconds(r.to_json()) for r in b]
    failed = [r for r in a if r.error is not None]
    assert failed and all(not r.success for r in failed)
    assert "inference failed on purpose" in failed[0].error


def test_bad_inputs_are_clear_errors(tmp_path, objects_dir):
    from rndf.evaluation.runner import evaluate

    def cfg(*extra):
        return compose_config("evaluate", ["task=bowl_on_mug", f"objects_dir={objects_dir}",
                                           f"eval.out_dir={tmp_path}/out", "eval.n_trials=1", *extra])

    (tmp_path / "nomesh").mkdir()
    with pytest.raises(RndfError, match="no mesh"):
        evaluate(cfg(f"task.parent.mesh_dir={tmp_path}/nomesh", "eval.method=oracle"))
    with pytest.raises(RndfError, match="does not exist"):
        evaluate(cfg(f"eval.parent_checkpoint={tmp_path}/none.ckpt"))
    with pytest.raises(RndfError, match="eval.method"):
        evaluate(cfg("eval.method=magic"))
    with pytest.raises(RndfError, match="eval.pose"):
        evaluate(cfg("eval.method=oracle", "eval.pose=sideways"))


def _posed_pair(task_name, objects_dir, seed):
    """The task's first parent and child instances in random poses, as a trial's setup."""
    from rndf.evaluation.relational import TrialSetup
    from rndf.geometry import make_pose, random_rotation

    task = load_task(task_name)
    parent = list_instances(objects_dir / task.parent)[0]
    child = list_instances(objects_dir / task.child)[0]
    rng = np.random.default_rng(seed)
    parent_pose = make_pose(random_rotation(rng), [0.4, 0.1, 0.9])
    child_pose = make_pose(random_rotation(rng), [0.5, 0.3, 1.1])
    return task, TrialSetup(parent, child, parent_pose, child_pose, parent_pose), rng


@pytest.mark.parametrize("task_name", ["mug_on_rack", "bowl_on_mug"])
def test_frame_errors_are_zero_on_the_relation_and_measure_a_lateral_miss(task_name, objects_dir):
    from rndf.evaluation.relational import frame_errors
    from rndf.geometry import make_pose, random_rotation, transform_points
    from rndf.tasks.oracle import hang_relation

    task, setup, rng = _posed_pair(task_name, objects_dir, seed=0)
    parent, child, parent_pose, child_pose = setup.parent, setup.child, setup.parent_pose, setup.child_pose
    c_origin, _ = child.frame(task.relation.child_frame)
    if task.relation.kind == "hang":   # the child frame somewhere on the peg
        goal = transform_points(parent_pose @ hang_relation(parent, child, task.relation, rng), c_origin[None])[0]
        axis = parent.frame(task.relation.parent_frame)[0] - parent.frame(task.relation.parent_base_frame)[0]
    else:                              # 3 cm up the rim's axis
        p_origin, axis = parent.frame(task.relation.parent_frame)
        goal = transform_points(parent_pose, (p_origin + 0.03 * axis / np.linalg.norm(axis))[None])[0]
    child_origin = transform_points(child_pose, c_origin[None])[0]

    def frames(parent_origin, child_origin):     # query frames at these origins (their rotation is not judged)
        return QueryFrames(localised={"parent": make_pose(random_rotation(rng), parent_origin).tolist(),
                                      "child": make_pose(random_rotation(rng), child_origin).tolist()})
    errs = frame_errors(task, setup, frames(goal, child_origin))
    assert errs["parent_frame_err_m"] < 1e-9 and errs["child_frame_err_m"] < 1e-9
    across = np.cross(parent_pose[:3, :3] @ axis, [1.0, 0.0, 0.0])
    across = 0.02 * across / np.linalg.norm(across)
    errs = frame_errors(task, setup, frames(goal + across, child_origin + [0, 0.01, 0]))
    assert np.isclose(errs["parent_frame_err_m"], 0.02) and np.isclose(errs["child_frame_err_m"], 0.01)
    # the registered frame is the one judged
    moved = frames(goal, child_origin)
    moved.registered = {"child": make_pose(np.eye(3), child_origin + [0.03, 0, 0]).tolist()}
    assert np.isclose(frame_errors(task, setup, moved)["child_frame_err_m"], 0.03)
    assert frame_errors(task, setup, QueryFrames()) == {}


def test_a_refining_method_is_also_judged_before_its_refinement(objects_dir, scene_cfg):
    task = load_task("bowl_on_mug")
    parents, children = list_instances(objects_dir / "mug"), list_instances(objects_dir / "bowl")
    oracle = _oracle(task, scene_cfg)

    def refined(obs):
        T_B = oracle.predict(obs).T_B
        away = np.eye(4)
        away[:3, 3] = [0.0, 0.12, 0.0]               # beside the mug: no contact
        return Prediction(T_B, StagePoses(localised=(away @ T_B).tolist(), refined=T_B.tolist()))
    records = run_trials(task, "upright", CallablePredictor(refined, uses_truth=True), parents, children,
                         scene_cfg, 2, seed=5)
    assert all(r.success and not r.before_refinement.success for r in records)
    assert not any(r.before_refinement.contact for r in records)
    m = summarise(records, task.name, "upright", "rndf_ebm")
    assert m["before_refinement"]["success_rate"] == 0.0 and m["success_rate"] == 1.0
    assert m["before_refinement"]["gained"] == 2 and m["before_refinement"]["lost"] == 0
    assert m["spec_success_rate"] == 1.0 and m["before_refinement"]["spec_success_rate"] == 0.0
    # the relation error: zero for the oracle, the 12 cm sideways for the unrefined pose (the rim's axis is up)
    assert m["median_relation_err_m"] < 1e-6 and m["median_relation_err_deg"] < 1e-3
    assert np.isclose(m["before_refinement"]["median_relation_err_m"], 0.12)
    assert all(np.isclose(r.before_refinement.relation_err_m, 0.12) for r in records)


@pytest.mark.parametrize("task_name", ["mug_on_rack", "bowl_on_mug", "bottle_in_container"])
def test_relation_error_is_zero_on_the_oracle_and_measures_a_shift_and_a_tilt(task_name, objects_dir, scene_cfg):
    from scipy.spatial.transform import Rotation

    from rndf.evaluation.relational import relation_errors
    from rndf.geometry import make_pose
    from rndf.sim import Scene
    from rndf.tasks.oracle import oracle_relation

    task, setup, rng = _posed_pair(task_name, objects_dir, seed=3)
    parent, child, parent_pose, child_pose = setup.parent, setup.child, setup.parent_pose, setup.child_pose
    with Scene(scene_cfg, table=False) as scene:
        rel = oracle_relation(scene, parent, child, task.relation, rng)
    T_B = lambda placed: parent_pose @ placed @ np.linalg.inv(child_pose)  # noqa: E731
    errs = relation_errors(task, setup, T_B(rel))
    assert errs["relation_err_m"] < 1e-9 and errs["relation_err_deg"] < 1e-4

    if task.relation.kind == "hang":
        axis = parent.frame(task.relation.parent_frame)[0] - parent.frame(task.relation.parent_base_frame)[0]
    else:
        axis = parent.frame(task.relation.parent_frame)[1]
    across = np.cross(axis, [0.3, -0.5, 0.8])
    shift = make_pose(np.eye(3), 0.02 * across / np.linalg.norm(across))
    along = make_pose(np.eye(3), 0.004 * axis / np.linalg.norm(axis))   # the height is free (rest_on), or on the peg
    errs = relation_errors(task, setup, T_B(shift @ rel))
    assert np.isclose(errs["relation_err_m"], 0.02) and errs["relation_err_deg"] < 1e-4
    assert relation_errors(task, setup, T_B(along @ rel))["relation_err_m"] < 1e-9

    # tilt the child by 10 degrees about its frame origin, across its frame axis
    c_origin, c_axis = child.frame(task.relation.child_frame)
    tilt = Rotation.from_rotvec(np.radians(10) * np.cross(c_axis, [0.2, 0.9, 0.1]) /
                                np.linalg.norm(np.cross(c_axis, [0.2, 0.9, 0.1]))).as_matrix()
    about = make_pose(tilt, c_origin - tilt @ c_origin)
    errs = relation_errors(task, setup, T_B(rel @ about))
    assert errs["relation_err_m"] < 1e-9 and np.isclose(errs["relation_err_deg"], 10.0, atol=1e-6)


def test_a_killed_run_resumes_from_its_partial_log_and_only_with_the_same_setting(tmp_path, objects_dir):
    import json

    from rndf.evaluation.runner import PARTIAL, evaluate, provenance, resume_key

    def cfg(out, *extra):
        return compose_config("evaluate", ["task=bowl_on_mug", f"objects_dir={objects_dir}", "eval.method=oracle",
                                           f"eval.out_dir={out}", "eval.n_trials=3", "eval.seed=4", *extra])

    def trials(out):
        return [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]

    fresh = tmp_path / "fresh"
    assert evaluate(cfg(fresh))["resumed_trials"] == 0 and not (fresh / PARTIAL).exists()
    want = trials(fresh)

    # a run killed after its first trial, in the middle of writing the second
    killed = tmp_path / "killed"
    killed.mkdir()
    c = cfg(killed, "eval.threads=1")
    marked = {**want[0], "seconds": 12345.0}      # a mark: this trial was kept from the partial log
    key = resume_key(c, provenance(c, None, *_instances_of(c)))
    (killed / PARTIAL).write_text(json.dumps({"resume_key": key}) + "\n"
                                  + json.dumps(marked) + "\n" + '{"trial": 1, "succ')
    m = evaluate(c)
    got = trials(killed)
    assert m["resumed_trials"] == 1 and m["n_trials"] == 3 and not (killed / PARTIAL).exists()
    assert got[0]["seconds"] == 12345.0
    assert [_without_seconds(r) for r in got] == [_without_seconds(r) for r in want]

    # another seed is another setting: the log is not used
    other = tmp_path / "other"
    other.mkdir()
    c = cfg(other, "eval.seed=5")
    seed4 = cfg(other)
    key = resume_key(seed4, provenance(seed4, None, *_instances_of(seed4)))
    (other / PARTIAL).write_text(json.dumps({"resume_key": key}) + "\n"
                                 + json.dumps(marked) + "\n")
    m = evaluate(c)
    assert m["resumed_trials"] == 0 and trials(other)[0]["seconds"] != 12345.0


def _instances_of(cfg):
    """The evaluation's (parents, children) of a config on procedural objects, as provenance takes them."""
    return [list_instances(Path(cfg.objects_dir) / cfg.task[role].category) for role in ("parent", "child")]


def test_the_resume_key_leaves_out_how_the_learned_inputs_are_trained(objects_dir):
    """The profile's training settings only say how the checkpoints are made (they are inputs,
    hashed): a run keeps its key when they change, and another seed still changes the key."""
    from rndf.evaluation.runner import provenance, resume_key

    def key(*extra):
        c = compose_config("evaluate", ["task=bowl_on_mug", f"objects_dir={objects_dir}", "eval.method=oracle",
                                        "eval.n_trials=2", *extra])
        return resume_key(c, provenance(c, None, *_instances_of(c)))

    assert key() == key("profile.train_ndf.max_steps=10", "profile.train_ebm.lr=0.5")
    assert key() != key("eval.seed=5")


def test_a_finished_run_is_reused_only_by_the_same_setting_and_code(tmp_path, objects_dir):
    import json

    from rndf.evaluation.runner import evaluate

    def cfg(*extra):
        return compose_config("evaluate", ["task=bowl_on_mug", f"objects_dir={objects_dir}", "eval.method=oracle",
                                           f"eval.out_dir={tmp_path}", "eval.n_trials=2", "eval.seed=4", *extra])

    first = evaluate(cfg())
    assert first["resumed_trials"] == 0
    metrics = tmp_path / "metrics.json"
    m, prov = json.loads(metrics.read_text()), json.loads((tmp_path / "provenance.json").read_text())
    assert prov["resume_key"] and prov["source_sha256"] and not {"provenance", "resume_key"} & set(m)

    again = evaluate(cfg("eval.threads=1"))         # threads do not change an outcome
    assert again["resumed_trials"] == 2 and again["success_rate"] == first["success_rate"]
    longer = evaluate(cfg("eval.n_trials=3"))
    assert longer["resumed_trials"] == 2 and longer["n_trials"] == 3

    # another seed, or the same setting judged by other code, judges every trial again
    assert evaluate(cfg("eval.n_trials=3", "eval.seed=5"))["resumed_trials"] == 0
    assert evaluate(cfg("eval.n_trials=3"))["resumed_trials"] == 0
    assert evaluate(cfg("eval.n_trials=3"))["resumed_trials"] == 3
    prov["source_sha256"] = "0" * 64
    (tmp_path / "provenance.json").write_text(json.dumps(prov))
    assert evaluate(cfg("eval.n_trials=3"))["resumed_trials"] == 0
    assert evaluate(cfg("eval.n_trials=3", "eval.resume=false"))["resumed_trials"] == 0
    # a recording run judges its trials again: the finished run has no recordings to give
    assert evaluate(cfg("eval.n_trials=3"))["resumed_trials"] == 3
    assert evaluate(cfg("eval.n_trials=3", "eval.record=true", "eval.record_formats=[mcap]"))["resumed_trials"] == 0


def test_the_energy_curve_is_the_mean_over_trials_and_counts_monotone_descents():
    from rndf.evaluation.relational import energy_curve

    def refined(energies, seconds):
        return TrialRecord(trial=0, seed=0, steps=StepRecords(refinement={"energies": energies, "seconds": seconds}))
    records = [refined([0.0, -1.0, -2.0], 0.5), refined([0.0, -3.0, -2.0], 1.5),
               TrialRecord(trial=2, seed=0), TrialRecord(trial=3, seed=0, error="RndfError: empty cloud")]
    m = energy_curve(records)
    assert m["energy_curve"] == [0.0, -2.0, -2.0] and m["energy_fell_every_step"] == 0.5 and m["energy_trials"] == 2
    assert m["refine_seconds_per_trial"] == 1.0
    assert energy_curve(records[2:]) == {}
    assert "energy_curve" in summarise(records[:2], "t", "upright", "rndf_ebm")


def test_the_registration_summary_counts_accepted_trials_and_their_median_shifts():
    from rndf.evaluation.relational import registration_summary

    def trial(registration):
        return TrialRecord(trial=0, seed=0, seconds=1.0, steps=StepRecords(registration=registration))

    def reg(parent, child, seconds):
        return trial({"accepted": True, "parent": {"shift_m": parent}, "child": {"shift_m": child}, "seconds": seconds})

    refused = trial({"accepted": False, "reason": "no demo", "seconds": 4.0})
    records = [reg(0.01, 0.002, 1.0), reg(0.03, 0.004, 1.0), reg(0.02, 0.009, 2.0), refused, trial(None)]
    m = registration_summary(records)["registration"]
    assert m["trials"] == 4 and m["accepted"] == 3 and m["seconds_per_trial"] == 2.0
    assert m["median_parent_shift_m"] == 0.02 and m["median_child_shift_m"] == 0.004
    assert registration_summary(records[3:4])["registration"]["accepted"] == 0
    assert registration_summary([trial(None)]) == {}
    assert summarise(records, "t", "upright", "rndf")["registration"] == m


def test_the_specs_success_rate_leaves_out_only_the_overlap_limit():
    from rndf.evaluation.relational import spec_success_rate

    from dataclasses import replace

    ok = Judgement(success=True, spec_success=True, contact=True, upright=True, no_penetration=True, in_place=True,
                   fell_away=True)
    overlapping = replace(ok, success=False, no_penetration=False, penetration_m=0.008)   # fell away, 8 mm in
    stuck = replace(overlapping, fell_away=False, spec_success=False)
    tilted = replace(ok, success=False, upright=False, spec_success=False)
    judged = [ok, overlapping, stuck, tilted, Judgement()]
    assert spec_success_rate(judged) == 0.4 and spec_success_rate([]) is None
    records = [TrialRecord(trial=i, seed=0, judged=j, seconds=1.0) for i, j in enumerate(judged)]
    records[-1].error = "x"
    m = summarise(records, "t", "upright", "rndf")
    assert m["success_rate"] == 0.2 and m["spec_success_rate"] == 0.4 and m["errors"] == 1
    assert m["success_ci95"] == pytest.approx([0.0362, 0.6245], abs=1e-4)     # Wilson, 1 of 5


def test_reused_localisations_give_the_same_poses_and_only_from_the_same_setting(tmp_path, objects_dir):
    import json

    from rndf.evaluation.runner import evaluate

    def cfg(out, *extra):
        return compose_config("evaluate", ["task=bowl_on_mug", f"objects_dir={objects_dir}", "eval.method=rndf",
                                           f"eval.out_dir={out}", "eval.n_trials=2", "eval.seed=4", "eval.threads=1",
                                           "eval.localize.n_inits=2", "eval.localize.n_iters=4",
                                           "eval.localize.prune_after=null", *extra])

    def trials(out):
        return [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]

    first = tmp_path / "first"
    evaluate(cfg(first, "eval.clearance.enabled=false"))
    again = tmp_path / "again"
    m = evaluate(cfg(again, "eval.clearance.enabled=false", f"eval.predictions_from={first}"))
    assert json.loads((again / "provenance.json").read_text())["localisations_from"] == str(first) and m["seed"] == 4
    assert [r["T_B"] for r in trials(again)] == [r["T_B"] for r in trials(first)]
    placed = tmp_path / "placed"
    m = evaluate(cfg(placed, f"eval.predictions_from={first}"))
    assert [r["poses"]["predicted"] for r in trials(placed)] == [r["T_B"] for r in trials(first)]
    assert all(r["poses"]["placed"] == r["T_B"] for r in trials(placed))
    assert m["placement"]["trials"] == 2
    # a placed run passes on its unplaced poses
    unplaced = tmp_path / "unplaced"
    evaluate(cfg(unplaced, "eval.clearance.enabled=false", f"eval.predictions_from={placed}"))
    assert [r["T_B"] for r in trials(unplaced)] == [r["T_B"] for r in trials(first)]

    with pytest.raises(RndfError, match="no metrics.json and trials.jsonl"):
        evaluate(cfg(tmp_path / "x", f"eval.predictions_from={tmp_path}/nothing"))
    with pytest.raises(RndfError, match="needs an rndf or rndf_ebm run of bowl_on_mug / arbitrary"):
        evaluate(cfg(tmp_path / "x", f"eval.predictions_from={first}", "eval.pose=arbitrary"))
    with pytest.raises(RndfError, match="seed 4"):
        evaluate(cfg(tmp_path / "x", f"eval.predictions_from={first}", "eval.seed=5"))
    with pytest.raises(RndfError, match="needs eval.method rndf"):
        evaluate(cfg(tmp_path / "x", f"eval.predictions_from={first}", "eval.method=patch_match"))


def test_local_registration_refines_the_reused_localisations(tmp_path, objects_dir):
    """eval.local_registration moves the query frames by the demo patches and keeps what it was given;
    a registered run passes its localisations on as they were found; old records are a clear error."""
    import json

    from rndf.evaluation.runner import evaluate

    def cfg(out, *extra):
        return compose_config("evaluate", ["task=bowl_on_mug", f"objects_dir={objects_dir}", "eval.method=rndf",
                                           f"eval.out_dir={out}", "eval.n_trials=2", "eval.seed=4", "eval.threads=1",
                                           "eval.localize.n_inits=4", "eval.localize.n_iters=60",
                                           "eval.localize.prune_after=null", "eval.clearance.enabled=false",
                                           "eval.local_registration.enabled=false", *extra])

    def trials(out):
        return [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]

    first = tmp_path / "first"
    evaluate(cfg(first))
    registered = tmp_path / "registered"
    evaluate(cfg(registered, f"eval.predictions_from={first}", "eval.local_registration.enabled=true"))
    assert "models/patches_bowl_on_mug.pt" in json.loads((registered / "provenance.json").read_text())["inputs"]
    for a, b in zip(trials(first), trials(registered)):
        assert b["poses"]["localised"] == a["T_B"] and b["poses"]["registered"] == b["T_B"]
        assert b["frames"]["localised"] == a["frames"]["localised"] and a["frames"]["registered"] == {}
        reg = b["steps"]["registration"]
        if reg["accepted"]:
            T_p, T_c = (np.asarray(b["frames"]["registered"][role]) for role in ("parent", "child"))
            assert np.allclose(b["T_B"], T_p @ np.linalg.inv(T_c))
            assert np.allclose(T_p[:3, :3], np.asarray(a["frames"]["localised"]["parent"])[:3, :3])  # translation only
            assert reg["parent"]["shift_m"] <= 0.03 + 1e-9 and reg["child"]["shift_m"] <= 0.03 + 1e-9
    assert any(r["steps"]["registration"]["accepted"] for r in trials(registered))
    again = tmp_path / "again"
    evaluate(cfg(again, f"eval.predictions_from={registered}"))
    assert [r["T_B"] for r in trials(again)] == [r["T_B"] for r in trials(first)]

    old = tmp_path / "old"
    old.mkdir()
    (old / "metrics.json").write_text((first / "metrics.json").read_text())
    stripped = []
    for r in trials(first):
        r["frames"] = {"localised": {}, "registered": {}}
        stripped.append(json.dumps(r))
    (old / "trials.jsonl").write_text("\n".join(stripped) + "\n")
    out = tmp_path / "x"
    evaluate(cfg(out, f"eval.predictions_from={old}", "eval.local_registration.enabled=true"))
    assert all("predates them" in r["error"] for r in trials(out))


def test_every_trial_is_rejudged_from_its_record_alone(tmp_path, objects_dir):
    """The record holds the instances, the judged parent pose and the released and settled child
    poses: the check runs again on them and gives each criterion and the settled pose again; a
    record rewritten to another outcome is caught; a version-1 record is a clear error."""
    import json

    from rndf.evaluation.runner import evaluate
    from rndf.evaluation.rejudge import main as rejudge_main, rejudge_run

    out = tmp_path / "run"
    m = evaluate(compose_config("evaluate", ["task=mug_on_rack", f"objects_dir={objects_dir}", "eval.method=oracle",
                                             "eval.pose=arbitrary", f"eval.out_dir={out}", "eval.n_trials=3",
                                             "eval.seed=4"]))
    assert m["success_rate"] == 1.0 and m["held_success_rate"] == 1.0 and m["rates"]["in_place"] == 1.0
    records = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    for r in records:
        assert r["record_version"] == 3 and r["seed"] == 4 and r["judged"]["placement"]["handle_encloses_peg"]
        assert r["parent_judged_pose"] and {"placed_child_pose", "final_child_pose", "spec_success"} <= set(r["judged"])
    res = rejudge_run(out)
    assert res["summary"]["reproduced"] == 3 and res["summary"]["success_rate"] == 1.0
    assert res["summary"]["held_rate"] == res["summary"]["spec_rate"] == 1.0

    tampered, old = tmp_path / "tampered", tmp_path / "v1"
    def moved(r):
        settled = (np.asarray(r["judged"]["final_child_pose"]) + 0.01).tolist()
        return {**r, "judged": {**r["judged"], "final_child_pose": settled}}
    for d, change in ((tampered, moved), (old, lambda r: {k: v for k, v in r.items() if k != "record_version"})):
        d.mkdir()
        for name in ("metrics.json", "provenance.json"):
            (d / name).write_text((out / name).read_text())
        (d / "trials.jsonl").write_text("".join(json.dumps(change(r)) + "\n" for r in records))
    assert rejudge_run(tampered)["summary"]["reproduced"] == 0
    with pytest.raises(RndfError, match="trial record version 1"):
        rejudge_run(old)
    rejudge_main([str(out), "--out", str(tmp_path / "r.json")])
    assert json.loads((tmp_path / "r.json").read_text())[0]["summary"]["n_trials"] == 3


def test_trials_judged_in_two_processes_are_those_of_one(tmp_path, objects_dir):
    """eval.workers=2: each process has its own PyBullet client and predictor; the records (all
    but the seconds) and the metrics are those of one process, in trial order."""
    import json

    from rndf.evaluation.runner import evaluate

    def run(out, *extra):
        m = evaluate(compose_config("evaluate", ["task=mug_on_rack", f"objects_dir={objects_dir}",
                                                 "eval.method=oracle", "eval.pose=both_arbitrary", f"eval.out_dir={out}",
                                                 "eval.n_trials=4", "eval.seed=9", *extra]))
        recs = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
        return m, [_without_seconds(r) for r in recs]

    m1, one = run(tmp_path / "one", "eval.workers=1", "eval.threads=1")
    m2, two = run(tmp_path / "two", "eval.workers=2", "eval.threads=2")
    assert [r["trial"] for r in two] == [0, 1, 2, 3] and one == two
    keys = [json.loads((tmp_path / d / "provenance.json").read_text())["resume_key"] for d in ("one", "two")]
    assert m1["success_rate"] == m2["success_rate"] and keys[0] == keys[1]
    with pytest.raises(RndfError, match="eval.workers=0"):
        run(tmp_path / "none", "eval.workers=0")


def test_trials_judged_elsewhere_join_the_resumed_ones_in_trial_order():
    """run_trials with `map_trials`: the resumed trials are kept, only the others are handed out,
    and the records come back in trial order, each reported once."""
    task = load_task("bowl_on_mug")
    asked, seen = [], []

    def elsewhere(indices):
        asked.extend(indices)
        return (TrialRecord(trial=i, seed=0, child="worker") for i in indices)

    done = {1: TrialRecord(trial=1, seed=0, child="log"), 3: TrialRecord(trial=3, seed=0, child="log")}
    recs = run_trials(task, "upright", None, [], [], {}, 5, seed=0, on_trial=seen.append, done=done,
                      map_trials=elsewhere)
    assert asked == [0, 2, 4] and [r.trial for r in seen] == [0, 2, 4]
    assert [(r.trial, r.child) for r in recs] == [(0, "worker"), (1, "log"), (2, "worker"), (3, "log"), (4, "worker")]


@pytest.mark.parametrize("run", ["bowl_on_mug/upright/rndf_ebm", "mug_on_rack/arbitrary/patch_match"])
def test_version_2_records_are_read_and_summarise_to_their_committed_metrics(run):
    """The committed runs' records are version 2 (flat outcome keys, `info["T_B_before_*"]`): read
    as records they give the same figures, and each step's pose lands where the chain put it."""
    import json
    from pathlib import Path

    from rndf.evaluation.trial_log import read_records

    d = Path(__file__).resolve().parents[2] / "metrics" / "matrix" / run
    raw = [json.loads(line) for line in (d / "trials.jsonl").read_text().splitlines()]
    assert {r["record_version"] for r in raw} == {2}
    records = read_records(d / "trials.jsonl")
    committed = json.loads((d / "metrics.json").read_text())
    m = summarise(records, committed["task"], committed["pose"], committed["method"])
    assert m == {k: v for k, v in committed.items() if k not in ("seed", "split", "resumed_trials")}
    for r, old in zip(records, raw):
        info = old.get("info", {})
        assert r.T_B == old.get("T_B") and r.judged.success == old["success"]
        if r.T_B is None:
            continue
        assert r.poses.placed == r.T_B and r.poses.predicted == info["T_B_before_placement"]
        if committed["method"] == "rndf_ebm":
            assert r.poses.refined == r.poses.predicted and r.poses.localised == info["T_B_before_registration"]
            assert r.poses.unrefined_placed == info["T_B_before_refinement"]
            assert r.poses.registered == info["T_B_before_refinement_before_placement"]
            assert r.frames.registered["child"] == info["child_query_pose"]
            assert r.frames.localised["child"] == info["child_query_pose_before_registration"]
            assert r.before_refinement.success == old["before_refinement"]["success"]
        else:
            assert r.poses.localised is None and r.frames == QueryFrames() and r.steps.clearance == info["placement"]
            assert r.steps.method == {k: v for k, v in info.items() if k not in ("T_B_before_placement", "placement")}
        assert TrialRecord.from_json(json.loads(json.dumps(r.to_json()))) == r


def test_an_evaluation_on_imported_meshes_imports_them_once_and_records_them(tmp_path, objects_dir, monkeypatch):
    import json

    import trimesh

    import rndf.objects.importer as importer
    from rndf.evaluation.runner import evaluate

    src = tmp_path / "bowls"
    src.mkdir()
    trimesh.creation.cylinder(radius=0.06, height=0.05, sections=32).apply_translation((0, 0, 0.025)).export(src / "puck.obj")
    calls = []
    real = importer.import_directory
    monkeypatch.setattr(importer, "import_directory", lambda *a, **k: calls.append(1) or real(*a, **k))

    def run(out):
        return compose_config("evaluate", ["task=bowl_on_mug", f"objects_dir={objects_dir}", f"data_root={tmp_path}/data",
                                           f"eval.out_dir={out}", "eval.n_trials=1", "eval.method=oracle",
                                           f"task.child.mesh_dir={src}", "objects.import.coacd.threshold=0.2",
                                           "objects.import.coacd.max_convex_hull=4", "objects.import.coacd.resolution=300",
                                           "objects.import.coacd.mcts_iterations=20"])
    evaluate(run(tmp_path / "a"))
    evaluate(run(tmp_path / "b"))
    assert len(calls) == 1                          # the second evaluation reads the cache
    inputs = json.loads((tmp_path / "b" / "provenance.json").read_text())["inputs"]
    imported = [p for p in inputs if p.startswith(f"{tmp_path}/data/imported/") and p.endswith("/bowl/manifest.json")]
    assert len(imported) == 1 and f"{objects_dir}/mug/manifest.json" in inputs
