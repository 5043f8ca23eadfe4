"""An evaluation split into shards (eval.trials=START:END) and merged is the run of one process."""

from __future__ import annotations

import json

import pytest

from rndf.errors import RndfError
from rndf.evaluation.runner import evaluate
from rndf.evaluation.shards import merge_shards
from tests.conftest import compose_config


def _untimed(d):
    if isinstance(d, dict):
        return {k: _untimed(v) for k, v in d.items() if "seconds" not in k}
    return d


def test_merged_shards_are_the_one_process_run(tmp_path, objects_dir):
    def run(out, *extra):
        evaluate(compose_config("evaluate", ["task=bowl_on_mug", f"objects_dir={objects_dir}", "method=oracle",
                                             "eval.pose=arbitrary", "eval.n_trials=4", "eval.seed=3",
                                             f"eval.out_dir={out}", *extra]))
        return out

    whole = run(tmp_path / "whole")
    a, b = run(tmp_path / "a", "eval.trials=0:1"), run(tmp_path / "b", "eval.trials=1:4")
    assert [json.loads(line)["trial"] for line in (b / "trials.jsonl").read_text().splitlines()] == [1, 2, 3]
    merged = tmp_path / "merged"
    merge_shards([b, a], merged)
    assert (merged / "metrics.json").read_text().count("\n") > 10
    assert _untimed(json.loads((merged / "metrics.json").read_text())) == \
        _untimed(json.loads((whole / "metrics.json").read_text()))
    # the same setting (resume key) and inputs; the config hash differs by eval.out_dir and eval.trials
    prov = [json.loads((d / "provenance.json").read_text()) for d in (merged, whole)]
    assert [{k: v for k, v in p.items() if k != "config_sha256"} for p in prov][0] == \
        [{k: v for k, v in p.items() if k != "config_sha256"} for p in prov][1]
    rows = lambda d: [_untimed(json.loads(x)) for x in (d / "trials.jsonl").read_text().splitlines()]  # noqa: E731
    assert rows(merged) == rows(whole)

    with pytest.raises(RndfError, match=r"trials \[1, 2, 3\] of the run's 4 are in no shard"):
        merge_shards([a], tmp_path / "x")
    with pytest.raises(RndfError, match="trial 0 is in two shards"):
        merge_shards([a, whole], tmp_path / "x")
    other = run(tmp_path / "other", "eval.trials=1:4", "eval.seed=4")
    with pytest.raises(RndfError, match="different settings"):
        merge_shards([a, other], tmp_path / "x")
    with pytest.raises(RndfError, match="eval.trials=3:9: needs 0 <= START < END <= eval.n_trials"):
        run(tmp_path / "bad", "eval.trials=3:9")
