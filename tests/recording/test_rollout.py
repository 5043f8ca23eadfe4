"""MCAP rollouts of evaluation trials, read back with the mcap reader: schemas, counts, metadata."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rndf.errors import RndfError
from rndf.evaluation.relational import trial_setup
from rndf.objects.instance import list_instances
from rndf.recording.foxglove import read_mcap, transform_array
from rndf.recording.inspect import summarise_rrd
from rndf.sim import Scene
from rndf.tasks import load_task
from rndf.tasks.oracle import oracle_relation
from rndf.tasks.success import check_success
from tests.conftest import compose_config


def test_recorded_evaluation_writes_a_rollout_and_a_trace_per_trial(tmp_path, objects_dir):
    from rndf.evaluation.runner import evaluate

    cfg = compose_config("evaluate", ["task=bowl_on_mug", f"objects_dir={objects_dir}", "eval.method=oracle",
                                      f"eval.out_dir={tmp_path}/out", "eval.n_trials=2", "eval.record=true",
                                      "eval.record_sim_every=20"])
    metrics = evaluate(cfg)
    assert metrics["success_rate"] == 1.0
    inputs = json.loads((tmp_path / "out" / "provenance.json").read_text())["inputs"]
    assert {f"{objects_dir}/mug/manifest.json", f"{objects_dir}/bowl/manifest.json"} <= set(inputs)
    task = load_task("bowl_on_mug")
    settle, flip = task.success.settle_steps, task.success.flip_steps
    for i in range(2):
        mc = read_mcap(tmp_path / "out" / "recordings" / f"trial_{i:04d}.mcap")
        assert mc.schemas["/parent/cloud"] == mc.schemas["/child/cloud"] == "foxglove.PointCloud"
        assert mc.schemas["/relation/T_B"] == "foxglove.FrameTransform"
        assert mc.schemas["/child/pose"] == "foxglove.PoseInFrame"
        assert mc.schemas["/outcome"] == mc.schemas["/check/phase"] == "foxglove.Log"
        n_poses = math.ceil(settle / 20) + 1 + math.ceil(flip / 20) + 1
        assert len(mc.messages["/child/pose"]) == len(mc.messages["/parent/pose"]) == n_poses
        assert [m.message for _, m in mc.messages["/check/phase"]] == ["settle", "upside_down"]
        assert len(mc.messages["/parent/cloud"]) == len(mc.messages["/outcome"]) == 1
        times = [t for t, _ in mc.messages["/child/pose"]]
        assert times == sorted(times) and times[0] == 1_000_000_000
        assert json.loads(mc.first("/outcome").message)["success"] is True
        assert mc.metadata["outcome"]["success"] == "true"
        assert mc.metadata["trial"]["trial"] == str(i) and mc.metadata["trial"]["method"] == "oracle"
        assert mc.metadata["provenance"]["git_rev"] and any(
            k.startswith("sha256:") for k in mc.metadata["provenance"])
        record = json.loads((tmp_path / "out" / "trials.jsonl").read_text().splitlines()[i])
        assert np.allclose(transform_array(mc.first("/relation/T_B")), record["T_B"], atol=1e-6)
        summary = summarise_rrd(tmp_path / "out" / "recordings" / f"trial_{i:04d}.rrd")
        assert {"/world/parent/cloud", "/world/child/predicted", "/outcome"} <= set(summary)
    assert sorted(p.name for p in (tmp_path / "out" / "recordings").iterdir()) == [
        "trial_0000.mcap", "trial_0000.rrd", "trial_0001.mcap", "trial_0001.rrd"]   # no temp files left


def test_tracing_the_success_check_does_not_change_its_physics(objects_dir, scene_cfg):
    task = load_task("mug_on_rack")
    racks, mugs = list_instances(objects_dir / "rack"), list_instances(objects_dir / "mug")
    seen = []
    with Scene(scene_cfg) as scene:
        setup = trial_setup(scene, "upright", racks, mugs, np.random.default_rng(3))
        rel = oracle_relation(scene, setup.parent, setup.child, task.relation, np.random.default_rng(0))
        child = setup.parent_judged @ rel
        plain = check_success(scene, setup.parent, setup.child, setup.parent_judged, child, task.success,
                              relation=task.relation)
        traced = check_success(scene, setup.parent, setup.child, setup.parent_judged, child, task.success,
                               trace=lambda *a: seen.append(a), trace_every=7, relation=task.relation)
    assert plain.to_dict() == traced.to_dict()
    assert {a[0] for a in seen} == {"settle", "upside_down"}
    assert max(a[1] for a in seen if a[0] == "settle") == task.success.settle_steps


def test_truncated_or_missing_mcap_is_a_clear_error(tmp_path, objects_dir):
    from rndf.recording import RolloutWriter

    w = RolloutWriter(tmp_path / "a.mcap", {"trial": 0}, {"git_rev": "x"})
    w.clouds(np.random.rand(30, 3), np.random.rand(30, 3))
    w.prediction(np.eye(4))
    path = w.close()
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(path.read_bytes()[:-60])
    with pytest.raises(RndfError, match="bad.mcap"):
        read_mcap(bad)
    with pytest.raises(RndfError, match="does not exist"):
        read_mcap(tmp_path / "none.mcap")


def test_rerun_opens_a_rollout_with_its_own_mcap_loader(tmp_path):
    """What `rerun trial.mcap` does: Rerun's built-in MCAP data loader decodes every topic."""
    import rerun as rr

    from rndf.recording import RolloutWriter

    w = RolloutWriter(tmp_path / "trial.mcap", {"trial": 0}, {"git_rev": "x"})
    w.clouds(np.random.rand(50, 3), np.random.rand(40, 3))
    w.prediction(np.eye(4))
    for k in range(3):
        w.sim_trace("settle", 10 * k, 1 / 240, np.eye(4), np.eye(4))
    w.outcome(np.eye(4), None, {"success": True})
    w.close()
    rec = rr.RecordingStream("rndf-test", recording_id="native", send_properties=False)
    rec.save(tmp_path / "native.rrd")
    rec.log_file_from_path(tmp_path / "trial.mcap")
    rec.flush()
    rec.disconnect()
    entities = summarise_rrd(tmp_path / "native.rrd")
    for topic in ("/parent/cloud", "/child/cloud", "/relation/T_B", "/child/pose", "/outcome", "/check/phase"):
        assert topic in entities and not entities[topic]["static"], topic
