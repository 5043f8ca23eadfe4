"""The results report is generated from the metrics files, and the committed one is current."""

from __future__ import annotations

import json
from pathlib import Path

from rndf.evaluation.records import Judgement, TrialRecord
from rndf.evaluation.report import results_markdown
from rndf.evaluation.report_plots import stale_plots, write_plots

ROOT = Path(__file__).resolve().parents[2]


def test_the_committed_report_is_the_one_the_metrics_give():
    committed = (ROOT / "docs" / "results.md").read_text()
    assert committed == results_markdown(ROOT / "metrics"), \
        "docs/results.md is stale: regenerate it (python -m pipelines.report)"
    assert stale_plots(ROOT / "metrics", ROOT / "docs" / "img") == [], \
        "docs/img is stale: regenerate it (python -m pipelines.report)"
    from rndf.evaluation.report_plots import dvc_plot_tables

    for name, text in dvc_plot_tables(ROOT / "metrics", ROOT / "models").items():
        assert (ROOT / "metrics" / "plots" / name).read_text() == text, \
            f"metrics/plots/{name} is stale: regenerate it (python -m pipelines.report)"


def test_dvc_plots_show_renders_success_with_its_interval_on_a_categorical_axis():
    import subprocess
    import sys

    dvc = str(Path(sys.executable).parent / "dvc")
    out = subprocess.run([dvc, "plots", "show", "--json"], cwd=ROOT,   # the definitions in dvc.yaml
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    spec = json.loads(out.stdout)["data"]["metrics/plots/success.csv"][0]["content"]
    assert spec["encoding"]["y"]["type"] == "nominal" and spec["encoding"]["y"]["field"] == "cell"
    marks = [layer["mark"] if isinstance(layer["mark"], str) else layer["mark"]["type"] for layer in spec["layer"]]
    assert marks == ["bar", "errorbar"] and spec["layer"][1]["encoding"]["x2"]["field"] == "hi"


def _cell(root: Path, task: str, pose: str, method: str, outcomes: list[bool], seconds: float = 1.0) -> None:
    d = root / task / pose / method
    d.mkdir(parents=True)
    n = len(outcomes)
    (d / "metrics.json").write_text(json.dumps({
        "success_rate": sum(outcomes) / n, "success_ci95": [0.1, 0.9], "held_success_rate": 1.0,
        "spec_success_rate": 1.0, "n_trials": n, "seconds_per_trial": seconds}))
    (d / "trials.jsonl").write_text("".join(
        json.dumps(TrialRecord(trial=i, seed=0, judged=Judgement(success=ok)).to_json()) + "\n"
        for i, ok in enumerate(outcomes)))


def test_the_report_tables_every_cell_and_the_trials_that_changed(tmp_path):
    _cell(tmp_path / "matrix", "mug_on_rack", "upright", "rndf", [True, True, False, True], 2.0)
    _cell(tmp_path / "speed" / "previous_defaults", "mug_on_rack", "upright", "rndf", [True, False, True, True], 20.0)
    text = results_markdown(tmp_path)
    assert "| upright | R-NDF | 75 % | 10-90 % | 100 % | 100 % | 4 | 2.00 |" in text
    assert "| upright | Patch Match | not run |" in text and "| both_arbitrary | oracle (true poses) | not run |" in text
    assert "| mug_on_rack | upright | 75 % | 75 % | 1 (fail -> pass), 2 (pass -> fail) | 20.0, 2.0 |" in text


def test_the_committed_configuration_reference_is_the_one_conf_gives():
    from rndf.config_reference import configuration_markdown

    assert (ROOT / "docs" / "configuration.md").read_text() == configuration_markdown(ROOT / "conf"), \
        "docs/configuration.md is stale: regenerate it (python -m pipelines.report)"


def test_the_configuration_reference_has_every_key_with_its_comment(tmp_path):
    from rndf.config_reference import configuration_markdown

    (tmp_path / "stage.yaml").write_text("defaults:\n  - config\n  - _self_\n# the block\nblock:\n"
                                         "  a: 1      # one 'quoted #' thing\n  b: {x: 2}\nflag: true\n")
    (tmp_path / "grp").mkdir()
    (tmp_path / "grp" / "opt.yaml").write_text("# @package _global_\nkey: v  # chosen\n")
    text = configuration_markdown(tmp_path)
    assert "| `block` | | the block |" in text and "| `block.a` | `1` | one 'quoted #' thing |" in text
    assert "| `block.b` | `{x: 2}` |  |" in text and "| `flag` | `true` |  |" in text
    assert "Options: `opt`." in text and "| `key` | `v` | chosen |" in text


def test_plots_record_their_data_and_go_stale_when_it_changes(tmp_path):
    _cell(tmp_path / "matrix", "mug_on_rack", "upright", "rndf", [True, False])
    out = tmp_path / "img"
    (out).mkdir()
    (out / "matrix_old_task.png").write_bytes(b"")
    names = sorted(p.name for p in write_plots(tmp_path, out))
    assert names == ["matrix_mug_on_rack.png"]       # a plot per task with results
    assert not (out / "matrix_old_task.png").exists() and stale_plots(tmp_path, out) == []
    _cell(tmp_path / "matrix", "bowl_on_mug", "upright", "rndf", [True])
    assert stale_plots(tmp_path, out) == ["matrix_bowl_on_mug.png"]
    _cell(tmp_path / "matrix", "mug_on_multi_rack", "upright", "rndf", [True])   # a task the report did not know
    write_plots(tmp_path, out)
    assert sorted(p.name for p in out.glob("*.png"))[-1] == "matrix_mug_on_rack.png"
    assert (out / "matrix_mug_on_multi_rack.png").is_file() and stale_plots(tmp_path, out) == []


def test_the_report_tables_the_ablation_and_the_keypoint_gate(tmp_path):
    (tmp_path / "metrics" / "ablation" / "mug_on_rack").mkdir(parents=True)
    (tmp_path / "metrics" / "ablation" / "mug_on_rack" / "ablation.json").write_text(json.dumps({
        "task": "mug_on_rack", "variants": {"one_demo": {"upright": {
            "success_rate": 0.5, "n_trials": 10, "seconds_per_trial": 3.0, "rates": {}, "failures": {}}}}}))
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "ndf_mug.eval.json").write_text(json.dumps({
        "category": "mug", "checkpoint_sha256": "ab" * 32,
        "reconstruction": {"iou": 0.43, "near_surface_abs_err_m": 0.0026},
        "frames": [{"frame": "handle", "n_pairs": 50, "median_m": 0.0094, "p90_m": 0.0217, "within_2.5cm": 1.0}]}))
    text = results_markdown(tmp_path / "metrics")
    assert "| one_demo | upright | 50 % | 24-76 % | not recorded | not recorded | 10 | 3.00 |" in text
    assert "| mug | handle | 50 | 0.94 cm | 2.17 cm | 100 % | 0.43 | 2.6 mm | `abababababab` |" in text
