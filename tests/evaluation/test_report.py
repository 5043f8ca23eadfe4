"""The results report is generated from the metrics files, and the committed one is current."""

from __future__ import annotations

import json
from pathlib import Path

from rndf.evaluation.report import results_markdown

ROOT = Path(__file__).resolve().parents[2]


def test_the_committed_report_is_the_one_the_metrics_give():
    committed = (ROOT / "docs" / "results.md").read_text()
    assert committed == results_markdown(ROOT / "metrics"), \
        "docs/results.md is stale: regenerate it (python -m pipelines.report)"


def _cell(root: Path, task: str, pose: str, method: str, outcomes: list[bool], seconds: float = 1.0) -> None:
    d = root / task / pose / method
    d.mkdir(parents=True)
    n = len(outcomes)
    (d / "metrics.json").write_text(json.dumps({
        "success_rate": sum(outcomes) / n, "success_ci95": [0.1, 0.9], "held_success_rate": 1.0,
        "spec_success_rate": 1.0, "n_trials": n, "seconds_per_trial": seconds}))
    (d / "trials.jsonl").write_text("".join(json.dumps({"trial": i, "success": ok}) + "\n"
                                            for i, ok in enumerate(outcomes)))


def test_the_report_tables_every_cell_and_the_trials_that_changed(tmp_path):
    _cell(tmp_path / "matrix", "mug_on_rack", "upright", "rndf", [True, True, False, True], 2.0)
    _cell(tmp_path / "speed" / "previous_defaults", "mug_on_rack", "upright", "rndf", [True, False, True, True], 20.0)
    text = results_markdown(tmp_path)
    assert "| upright | R-NDF | 75 % | 10-90 % | 100 % | 100 % | 4 | 2.00 |" in text
    assert "| upright | Patch Match | not run |" in text and "| both_arbitrary | oracle (true poses) | not run |" in text
    assert "| mug_on_rack | upright | 75 % | 75 % | 1 (fail -> pass), 2 (pass -> fail) | 20.0, 2.0 |" in text
