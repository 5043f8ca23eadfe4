"""Rerun traces of a trial, read back headlessly: entity paths, iterations, inits, bad files."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rndf.demos import read_demos
from rndf.demos.make import make_demos
from rndf.errors import RndfError
from rndf.evaluation.predictors import CallablePredictor
from rndf.evaluation.relational import run_trials
from rndf.inference.relation import LocalizeSettings, build_targets, infer_relation
from rndf.models import NDF, NDFConfig
from rndf.objects.instance import list_instances
from rndf.recording import TrialRecorder
from rndf.recording.inspect import summarise_rrd
from rndf.tasks import load_task

TINY = NDFConfig(encoder_width=8, latent_dim=16, decoder_width=16, n_blocks=1, knn=8,
                 normalize_scale=True, normalize_latent=True)
S = LocalizeSettings(n_inits=3, n_iters=12, n_points=200)


def _bowl_on_mug(tmp_path, objects_dir, scene_cfg, n_demos, seed):
    """The task, its instances, `n_demos` demos (of `seed`) and two untrained tiny NDFs."""
    task = load_task("bowl_on_mug")
    mugs, bowls = list_instances(objects_dir / "mug"), list_instances(objects_dir / "bowl")
    make_demos(task, mugs, bowls, scene_cfg, n_demos, seed, tmp_path / "demos", {})
    torch.manual_seed(0)
    return task, mugs, bowls, NDF(TINY, "mug").eval(), NDF(TINY, "bowl").eval()


def test_recorded_trial_reads_back_with_every_init_and_iteration(tmp_path, objects_dir, scene_cfg):
    task, mugs, bowls, mug, bowl = _bowl_on_mug(tmp_path, objects_dir, scene_cfg, 1, 0)
    targets = build_targets(task.name, mug, bowl, read_demos(tmp_path / "demos"), n_query=20, rounds=0,
                            settings=S)

    def infer(obs, recorder):
        return infer_relation(mug, bowl, targets, obs.parent_points, obs.child_points, S, obs.seed, recorder).T_B, {}
    predict = CallablePredictor(infer, records=True, with_recorder=True)

    path = tmp_path / "rec" / "trial_0000.rrd"
    records = run_trials(task, "upright", predict, mugs, bowls, scene_cfg, 1, seed=0,
                         recorder_for=lambda i: TrialRecorder(path, every=4))
    assert records[0].recordings == [str(path)] and records[0].error is None
    summary = summarise_rrd(path)
    for role in ("parent", "child"):
        for k in range(S.n_inits):
            # iterations 0, 4, 8 and the last (12)
            assert summary[f"/world/{role}/query/init_{k}"]["rows"] == 4
            assert "opt_iter" in summary[f"/opt/{role}/loss/init_{k}"]["timelines"]
        assert f"/world/{role}/query/init_{S.n_inits}" not in summary
        for entity in ("cloud", "frame", "query/best"):
            assert f"/world/{role}/{entity}" in summary
    assert "/world/child/predicted" in summary and "/outcome" in summary


def test_truncated_or_missing_recording_is_a_clear_error(tmp_path):
    rec = TrialRecorder(tmp_path / "a.rrd")
    rec.clouds(np.random.rand(30, 3), np.random.rand(30, 3))
    path = rec.close()
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(path.read_bytes()[:40])
    with pytest.raises(RndfError, match="bad.rrd"):
        summarise_rrd(bad)
    with pytest.raises(RndfError, match="does not exist"):
        summarise_rrd(tmp_path / "none.rrd")


def test_target_building_recording_has_each_demo_and_each_round(tmp_path, objects_dir, scene_cfg):
    from rndf.recording.rerun_targets import TargetsRecorder

    task, _, _, mug, bowl = _bowl_on_mug(tmp_path, objects_dir, scene_cfg, 2, 1)
    rec = TargetsRecorder(tmp_path / "targets.rrd")
    build_targets(task.name, mug, bowl, read_demos(tmp_path / "demos"), n_query=20, rounds=2, settings=S,
                  recorder=rec)
    summary = summarise_rrd(rec.close())
    for k in range(2):
        assert summary[f"/demos/demo_{k:03d}/parent/cloud"]["static"]
        assert summary[f"/align/loss/demo_{k:03d}"]["rows"] == 2                      # rounds 1, 2
        assert "align_round" in summary[f"/demos/demo_{k:03d}/query"]["timelines"]
    assert summary["/demos/demo_000/query"]["rows"] == 3                              # + the reference
    assert "/demos/demo_000/keypoint" in summary and "/demos/demo_001/keypoint" not in summary
