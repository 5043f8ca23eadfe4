"""The ablation stage end to end on tiny models: ablation targets, evaluations, metrics and plots."""

from __future__ import annotations

import csv
import json
import shutil

import pytest
import torch
from hydra import initialize_config_dir

from rndf.demos.make import make_demos
from rndf.models import NDF, NDFConfig
from rndf.models.checkpoint import save_ndf
from rndf.objects.instance import list_instances
from rndf.tasks import load_task
from tests.conftest import CONF

TINY = NDFConfig(encoder_width=8, latent_dim=16, decoder_width=16, n_blocks=1, knn=8,
                 normalize_scale=True, normalize_latent=True)


def test_ablation_writes_one_row_per_variant_and_pose(tmp_path, objects_dir, scene_cfg, monkeypatch):
    from hydra import compose

    from pipelines.ablation import run_ablation

    for cat in ("mug", "bowl"):
        shutil.copytree(objects_dir / cat, tmp_path / "data" / "objects" / cat)
    task = load_task("bowl_on_mug")
    objects = tmp_path / "data" / "objects"
    make_demos(task, list_instances(objects / "mug"), list_instances(objects / "bowl"), scene_cfg, 2, 1,
               tmp_path / "data" / "demos" / "bowl_on_mug", {})
    torch.manual_seed(0)
    for cat in ("mug", "bowl"):
        save_ndf(tmp_path / "models" / f"ndf_{cat}.ckpt", NDF(TINY, cat), {}, "none", {})
    monkeypatch.chdir(tmp_path)
    fast = "{n_inits: 2, n_iters: 4, lr: 0.01, n_points: 200}"
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="ablation", overrides=[
            "task=bowl_on_mug", "profile=quick", "poses=[upright]", "n_trials=2",
            "~variants.demos_aligned", "~variants.demos_aligned_ebm",
            # eval_overrides come last: the tiny localisation, and one trial instead of n_trials
            # (random inits: tiny NDFs have no frame head)
            f"eval_overrides=['eval/localize=random','eval.localize={fast}','eval.n_trials=1']"])
        # the targets' own localisation settings, made tiny through their config
        from pipelines import ablation

        original = ablation._compose
        monkeypatch.setattr(ablation, "_compose", lambda name, o: original(
            name, [*o, f"localize={fast}"] if name == "build_targets" else o))
        res = run_ablation(cfg)
    out = tmp_path / "metrics" / "ablation" / "bowl_on_mug"
    summary = json.loads((out / "ablation.json").read_text())
    assert set(summary["variants"]) == {"one_demo", "demos_unaligned"}
    assert summary["variants"]["one_demo"]["upright"]["n_trials"] == 1
    rows = list(csv.DictReader(open(out / "ablation.csv")))
    assert [(r["variant"], r["pose"]) for r in rows] == [("one_demo", "upright"), ("demos_unaligned", "upright")]
    assert (out / "runs" / "targets_one_demo.pt").is_file() and (out / "runs" / "one_demo_upright" / "metrics.json").is_file()
    from rndf.inference.relation import RelationTargets

    assert RelationTargets.load(out / "runs" / "targets_one_demo.pt").meta["n_demos"] == 1
    assert RelationTargets.load(out / "runs" / "targets_demos_unaligned.pt").meta["alignment"] == "keypoints"
    assert "one_demo (rndf)" in res["table"]

    # run again (as after a kill): the targets built by the same settings and code are kept, and
    # each finished evaluation is reused trial for trial
    built = {p: p.stat().st_mtime_ns for p in (out / "runs").glob("targets_*.pt")}
    import pipelines.build_targets as build_targets

    monkeypatch.setattr(build_targets, "build", lambda c: pytest.fail(f"rebuilt {c.out_path}"))
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        again = run_ablation(cfg)
    assert {p: p.stat().st_mtime_ns for p in built} == built and len(built) == 2
    assert all(again["variants"][v]["upright"]["success_rate"] == res["variants"][v]["upright"]["success_rate"]
               for v in res["variants"])
    for v in ("one_demo", "demos_unaligned"):
        assert json.loads((out / "runs" / f"{v}_upright" / "metrics.json").read_text())["resumed_trials"] == 1
    from pipelines.build_targets import built_by

    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        other = compose(config_name="build_targets", overrides=[
            "task=bowl_on_mug", "profile=quick", "n_demos=2", "rounds=0",
            f"out_path={out / 'runs' / 'targets_one_demo.pt'}", f"localize={fast}"])
    assert not built_by(other)          # other settings than the file's


@pytest.fixture
def stubbed_stages(tmp_path, monkeypatch):
    """The ablation with its target builds and evaluations recorded, not run: (built out_paths,
    evaluated eval configs)."""
    import pipelines.build_targets as build_targets
    import rndf.evaluation.runner as evaluate

    builds, evaluated = [], []
    monkeypatch.setattr(build_targets, "build", lambda cfg: builds.append(cfg.out_path))
    monkeypatch.setattr(evaluate, "evaluate", lambda cfg: evaluated.append(cfg.eval) or {
        "table": "", "success_rate": 0.5, "rates": {}, "failures": {}, "n_trials": 2, "seconds_per_trial": 1.0,
        "task": cfg.task.name, "pose": cfg.eval.pose, "method": cfg.eval.method})
    monkeypatch.setattr("rndf.evaluation.relational.markdown_table", lambda rows: "table")
    monkeypatch.chdir(tmp_path)
    return builds, evaluated


def test_a_variant_built_as_the_release_uses_the_release_targets_and_equal_variants_share_a_build(
        stubbed_stages):
    from hydra import compose

    from pipelines.ablation import run_ablation

    builds, calls = stubbed_stages
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="ablation", overrides=[
            "task=mug_on_rack", "poses=[upright]", "out_dir=out", "~variants",
            "+variants={as_release: {targets: {rounds: 3, alignment: rounds}, method: rndf},"
            " unaligned: {targets: {rounds: 0, alignment: keypoints}, method: rndf},"
            " unaligned_ebm: {targets: {rounds: 0, alignment: keypoints}, method: rndf_ebm}}"])
        run_ablation(cfg)
    assert builds == ["out/runs/targets_unaligned.pt"]
    evaluated = [(e.targets, e.method, e.predictions_from) for e in calls]
    # each (targets, pose) is localised once: the release's by the evaluation matrix, the unaligned
    # targets by the first variant that has them
    assert evaluated == [("models/targets_mug_on_rack.pt", "rndf", "metrics/matrix/mug_on_rack/upright/rndf"),
                         ("out/runs/targets_unaligned.pt", "rndf", None),
                         ("out/runs/targets_unaligned.pt", "rndf_ebm", "out/runs/unaligned_upright")]


def test_the_release_variants_reuse_the_evaluate_stage_localisations_of_each_pose(stubbed_stages):
    """bowl_on_mug's release is the aligned construction; bottle_in_container's the unaligned one."""
    from hydra import compose

    from pipelines.ablation import run_ablation

    _, calls = stubbed_stages
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="ablation", overrides=["task=bowl_on_mug", "out_dir=out"])
        run_ablation(cfg)
    evaluated = [(e.method, e.pose, e.predictions_from) for e in calls]
    reused = "metrics/matrix/bowl_on_mug/{}/rndf"
    assert evaluated == [("rndf", "upright", None), ("rndf", "arbitrary", None),
                         ("rndf", "upright", None), ("rndf", "arbitrary", None),
                         ("rndf", "upright", reused.format("upright")), ("rndf", "arbitrary", reused.format("arbitrary")),
                         ("rndf_ebm", "upright", reused.format("upright")),
                         ("rndf_ebm", "arbitrary", reused.format("arbitrary"))]
    calls.clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        run_ablation(compose(config_name="ablation", overrides=["task=bottle_in_container", "out_dir=out2",
                                                                "poses=[upright]"]))
    evaluated = [(e.method, e.pose, e.predictions_from) for e in calls]
    assert evaluated == [("rndf", "upright", None),
                         ("rndf", "upright", "metrics/matrix/bottle_in_container/upright/rndf"),
                         ("rndf", "upright", None), ("rndf_ebm", "upright", "out2/runs/demos_aligned_upright")]
