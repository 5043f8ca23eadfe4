"""Failure modes of an evaluation's trials: exclusive, in the check's order; localised misses."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from rndf.errors import RndfError
from rndf.evaluation.failures import failure_mode, failure_modes, main, read_trials
from rndf.evaluation.records import Judgement, TrialRecord


def _judged(success, contact=True, upright=True, no_penetration=True, in_place=True, **extra):
    return Judgement(success=success, spec_success=success, contact=contact, upright=upright,
                     no_penetration=no_penetration, in_place=in_place, **extra)


def _trial(i, success, p=0.005, c=0.005, **criteria):
    return TrialRecord(trial=i, seed=0, judged=_judged(success, **criteria), parent_frame_err_m=p, child_frame_err_m=c)


RECORDS = [
    _trial(0, True),
    _trial(1, False, contact=False, no_penetration=False),          # sunk: penetration comes first
    _trial(2, False, upright=False, c=0.05),                        # the child's localisation missed
    _trial(3, False, contact=False, upright=False, p=0.03),
    TrialRecord(trial=4, seed=0, error="RndfError: empty cloud"),
    _trial(5, False, in_place=False),                               # held, but not where the task puts it
]


def test_each_failure_has_one_mode_in_the_checks_order():
    assert [failure_mode(r.judged, r.error) for r in RECORDS] == [None, "no_penetration", "upright", "contact",
                                                                  "error", "in_place"]
    m = failure_modes(RECORDS, near=0.015)
    assert m["successes"] == 1 and m["failures"] == {"error": 1, "segmentation": 0, "planning": 0, "grasp": 0,
                                                     "dropped": 0, "no_penetration": 1, "contact": 1,
                                                     "upright": 1, "in_place": 1, "no_distractor_contact": 0}
    assert m["localised_failures"] == 2     # only trials 1 and 5 had both frames within 1.5 cm
    assert failure_modes(RECORDS, near=0.06)["localised_failures"] == 4
    assert "before_refinement" not in m


def test_a_refined_run_is_also_counted_before_refinement():
    ok = _judged(True)
    sunk = _judged(False, no_penetration=False)
    records = [replace(RECORDS[0], before_refinement=sunk), replace(RECORDS[1], before_refinement=ok),
               replace(RECORDS[2], before_refinement=ok)]
    m = failure_modes([*records, RECORDS[4]])     # and a trial that failed before predicting
    assert m["before_refinement"]["n_trials"] == 4 and m["before_refinement"]["failures"]["error"] == 1
    m = failure_modes(records)
    assert m["successes"] == 1 and m["before_refinement"]["successes"] == 2
    assert m["before_refinement"]["failures"]["no_penetration"] == 1
    assert (m["gained"], m["lost"]) == (1, 2)


def test_reads_a_finished_run_or_the_partial_log_of_one_going(tmp_path, capsys):
    done, going = tmp_path / "done", tmp_path / "going"
    done.mkdir()
    going.mkdir()
    (done / "trials.jsonl").write_text("".join(json.dumps(r.to_json()) + "\n" for r in RECORDS))
    (going / "trials.partial.jsonl").write_text(json.dumps({"resume_key": "k"}) + "\n"
                                                + json.dumps(RECORDS[0].to_json()) + "\n" + '{"trial": 1, "su')
    assert read_trials(done) == RECORDS and [r.trial for r in read_trials(going)] == [0]
    main([str(done), str(going)])
    table = capsys.readouterr().out
    assert f"| {done} | 6 | 17% | 1 / 1 / 1 / 1 / 1 | 2 | - | 17% |" in table and f"| {going} | 1 | 100% |" in table
    with pytest.raises(RndfError, match="no trials.jsonl"):
        read_trials(tmp_path / "none")
    with pytest.raises(SystemExit, match="failures: error"):
        main([str(tmp_path / "none")])


def test_missing_relation_errors_are_computed_from_the_records_poses(objects_dir, scene_cfg):
    import numpy as np

    from rndf.evaluation.failures import add_relation_errors
    from rndf.evaluation.predictors import CallablePredictor, OraclePredictor, Prediction
    from rndf.evaluation.records import StagePoses
    from rndf.evaluation.relational import run_trials
    from rndf.objects.instance import list_instances
    from rndf.tasks import load_task

    task = load_task("bowl_on_mug")
    oracle = OraclePredictor(task, scene_cfg)

    def refined(obs):
        T_B = oracle.predict(obs).T_B
        away = np.eye(4)
        away[:3, 3] = [0.05, 0.0, 0.0]
        return Prediction(T_B, StagePoses(localised=(away @ T_B).tolist(), refined=T_B.tolist()))
    records = run_trials(task, "upright", CallablePredictor(refined, uses_truth=True), list_instances(objects_dir / "mug"),
                         list_instances(objects_dir / "bowl"), scene_cfg, 2, seed=8)
    want = [(r.judged.relation_err_m, r.before_refinement.relation_err_m) for r in records]
    for r in records:           # as a record without them
        for j in (r.judged, r.before_refinement):
            j.relation_err_m = j.relation_err_deg = None
    add_relation_errors(records, "bowl_on_mug", objects_dir)
    assert [(r.judged.relation_err_m, r.before_refinement.relation_err_m) for r in records] == want
    assert all(np.isclose(b, 0.05) and a < 1e-6 for a, b in want)
    m = failure_modes(records)
    assert np.isclose(m["before_refinement"]["median_relation_err_m"], 0.05) and m["median_relation_err_m"] < 1e-6
    missing = replace(records[0], parent="mug_9999", judged=replace(records[0].judged, relation_err_m=None))
    with pytest.raises(RndfError, match="--objects-dir must hold"):
        add_relation_errors([missing], "bowl_on_mug", objects_dir)


def test_the_unrefined_outcome_is_not_mixed_with_the_refined_one():
    # the refined pose holds; the unrefined one overlapped 7 mm and still fell away (the paper's rule passes it)
    unrefined = _judged(False, no_penetration=False, fell_away=True, penetration_m=0.007)
    unrefined.spec_success = True
    stuck = replace(unrefined, spec_success=False, fell_away=False)
    m = failure_modes([replace(_trial(0, True), before_refinement=unrefined),
                       replace(_trial(1, True), before_refinement=stuck)])
    assert m["spec_success_rate"] == 1.0 and m["before_refinement"]["spec_success_rate"] == 0.5
    assert m["before_refinement"]["successes"] == 0 and m["before_refinement"]["failures"]["no_penetration"] == 2
