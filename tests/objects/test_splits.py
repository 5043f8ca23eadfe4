"""Three splits, and only the evaluation reads the test split."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from rndf.errors import ConfigError, RndfError
from rndf.objects.instance import list_instances
from rndf.objects.splits import SPLITS, holder_of_test_split, reading_test_split, split_counts, split_of

REPO = Path(__file__).resolve().parents[2]
# the evaluation and the re-judging of its records: the only code that may hold reading_test_split
TEST_SPLIT_READERS = {"rndf/evaluation/runner.py", "rndf/evaluation/rejudge.py"}


def test_split_counts_from_the_profile_or_a_total():
    assert split_counts(None, 40, 10, 50) == {"train": 40, "val": 10, "test": 50}
    assert split_counts(100, 0, 0, 0, 0.1, 0.2) == {"train": 70, "val": 10, "test": 20}
    assert split_counts(3, 0, 0, 0, 0.1, 0.2) == {"train": 1, "val": 1, "test": 1}
    assert split_counts(2, 0, 0, 0, 0.1, 0.2) == {"train": 1, "val": 0, "test": 1}
    assert split_counts(1, 0, 0, 0, 0.1, 0.2) == {"train": 1, "val": 0, "test": 0}
    assert split_counts(5, 0, 0, 0, 0.0, 1.0) == {"train": 0, "val": 0, "test": 5}   # imported for evaluation
    with pytest.raises(ConfigError, match="together at most 1"):
        split_counts(10, 0, 0, 0, 0.5, 0.6)


def test_instances_are_train_then_val_then_test_by_index():
    counts = {"train": 2, "val": 1, "test": 3}
    assert [split_of(i, counts) for i in range(6)] == ["train", "train", "val", "test", "test", "test"]


def test_the_test_split_is_read_only_inside_the_evaluation(objects_dir):
    mugs = objects_dir / "mug"
    assert [i.meta["split"] for i in list_instances(mugs)] == ["train", "train", "val", "test"]
    assert len(list_instances(mugs, "val")) == 1
    with pytest.raises(RndfError, match="test split is read only by the evaluation.*split=val"):
        list_instances(mugs, "test")
    with reading_test_split("a test"):
        assert holder_of_test_split() == "a test"
        assert [i.name for i in list_instances(mugs, "test")] == ["mug_0003"]
    assert holder_of_test_split() is None
    with pytest.raises(RndfError, match="test split is read only"):
        list_instances(mugs, "test")
    with pytest.raises(ConfigError, match="not one of train, val, test"):
        list_instances(mugs, "validation")


def _calls(tree: ast.AST, name: str):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            if (isinstance(f, ast.Name) and f.id == name) or (isinstance(f, ast.Attribute) and f.attr == name):
                yield node


def _python_files():
    for top in ("rndf", "pipelines", "benchmarks", "scripts"):
        yield from sorted((REPO / top).rglob("*.py"))


def test_only_the_evaluation_reads_the_test_split():
    """No choice can be made on the test split: the keypoint gate (eval_ndf), NDF validation during
    training (its val shards), the sweeps and benchmarks all read train or val; only the evaluation
    holds `reading_test_split`, and no call anywhere names the test split for anything else."""
    holders, named = set(), []
    for path in _python_files():
        rel = path.relative_to(REPO).as_posix()
        tree = ast.parse(path.read_text())
        if any(True for _ in _calls(tree, "reading_test_split")) and rel != "rndf/objects/splits.py":
            holders.add(rel)
        for fn in ("list_instances", "NDFShards", "config_on_split", "release_on_train", "make_ndf_samples"):
            for call in _calls(tree, fn):
                for arg in [*call.args, *(k.value for k in call.keywords)]:
                    if isinstance(arg, ast.Constant) and arg.value == "test":
                        named.append(f"{rel}:{call.lineno} {fn}(..., 'test')")
        for node in ast.walk(tree):   # argparse defaults: a benchmark's --split
            if isinstance(node, ast.keyword) and node.arg == "default" and isinstance(node.value, ast.Constant) \
                    and node.value.value == "test":
                named.append(f"{rel}:{node.value.lineno} default='test'")
    assert holders <= TEST_SPLIT_READERS, f"only the evaluation may read the test split: {sorted(holders)}"
    assert not named, "calls that read the test split outside the evaluation:\n" + "\n".join(named)


def test_stages_that_choose_read_val(tmp_path, ranges):
    """The NDF data's validation shards come from val instances and NDF training validates on them; an
    objects dir with a test split only gives eval_ndf's and the shards' readers nothing to read."""
    from rndf.data.ndf_samples import make_ndf_samples
    from rndf.objects.dataset import make_procedural

    make_procedural("bowl", ranges["bowl"], tmp_path / "objects", {"test": 2}, seed=0)
    with pytest.raises(RndfError, match="no object instances in split val"):
        make_ndf_samples("bowl", tmp_path / "objects", tmp_path / "sdf", tmp_path / "out", {}, {},
                         {"n_samples": 0, "n_val_samples": 1, "shard_size": 1}, 0)
    assert set(SPLITS) == {"train", "val", "test"}


def test_only_the_widened_splits_draw_the_widened_ranges(tmp_path, ranges, widened_ranges):
    """objects.widened_splits: train and val draw the widened ranges; the test split's instances
    are those of the reference ranges alone, byte for byte."""
    import json

    from rndf.objects.dataset import make_procedural

    counts = {"train": 3, "val": 1, "test": 2}
    wide = {k: v for k, v in widened_ranges["mug"].items() if k not in ranges["mug"] or v != ranges["mug"][k]}
    make_procedural("mug", ranges["mug"], tmp_path / "ref", counts, seed=0)
    manifest = make_procedural("mug", ranges["mug"], tmp_path / "wide", counts, seed=0, widened=wide,
                               widened_splits=["train", "val"])
    assert manifest["source"]["widened"]["splits"] == ["train", "val"]
    for i in range(6):
        name = f"mug_{i:04d}"
        ref, new = ((tmp_path / d / "mug" / f"{name}.obj").read_bytes() for d in ("ref", "wide"))
        assert (ref == new) == (i >= 4), name
        params = json.loads((tmp_path / "wide" / "mug" / f"{name}.json").read_text())["params"]
        lo, hi = wide["handle_squareness"]
        assert (lo <= params["handle_squareness"] <= hi) if i < 4 else params["handle_squareness"] == 2.0
