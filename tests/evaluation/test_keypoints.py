"""A small keypoint-transfer run with the committed mug checkpoint (the gate, in miniature)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from rndf.evaluation.keypoints import TransferConfig, transfer_errors
from rndf.models import load_ndf
from rndf.objects.dataset import make_procedural
from rndf.objects.instance import list_instances

CKPT = Path(__file__).resolve().parents[2] / "models" / "ndf_mug.ckpt"


@pytest.fixture(scope="module")
def unseen_mugs(tmp_path_factory, ranges):
    # another seed than the training data's: instances the checkpoint has never seen
    root = tmp_path_factory.mktemp("unseen")
    make_procedural("mug", ranges["mug"], root, {"val": 4}, seed=1234)
    return list_instances(root / "mug")


@pytest.mark.slow      # ~1 min per frame on 2 cores; the release checkpoint's quality, not the code's
@pytest.mark.skipif(not CKPT.is_file(), reason="no committed mug checkpoint")
@pytest.mark.parametrize("frame", ["handle", "rim"])
def test_mug_frames_transfer_between_unseen_instances_in_arbitrary_poses(frame, unseen_mugs, scene_cfg):
    torch.set_num_threads(2)
    ndf = load_ndf(CKPT, category="mug")
    cfg = TransferConfig(n_pairs=4, n_iters=100, seed=0)
    result = transfer_errors(ndf, unseen_mugs, frame, scene_cfg, cfg)
    assert result["n_pairs"] == 4 and np.isfinite(result["seconds_per_pair"])
    # the handle and rim centres are 4-7 cm from a mug's centroid: transfer must beat that guess
    assert result["median_m"] < MAX_MEDIAN_M[frame], result["errors_m"]


MAX_MEDIAN_M = {"handle": 0.03, "rim": 0.03}


@pytest.mark.skipif(not CKPT.is_file(), reason="no committed mug checkpoint")
@pytest.mark.parametrize("same", [False, True])
def test_transfer_names_its_pairs_and_same_instance_uses_one_shape(same, unseen_mugs, scene_cfg):
    torch.set_num_threads(2)
    ndf = load_ndf(CKPT, category="mug")
    cfg = TransferConfig(n_pairs=3, n_inits=1, n_iters=1, n_query=50, seed=0, same_instance=same)
    result = transfer_errors(ndf, unseen_mugs, "handle", scene_cfg, cfg)
    names = {m.name for m in unseen_mugs}
    assert len(result["instances"]) == 3 and all(a in names and b in names for a, b in result["instances"])
    assert all((a == b) == same for a, b in result["instances"]), result["instances"]


@pytest.mark.skipif(not CKPT.is_file(), reason="no committed mug checkpoint")
def test_diagnosis_gives_the_miss_in_the_object_frame_and_the_loss_at_the_truth(unseen_mugs, scene_cfg):
    torch.set_num_threads(2)
    ndf = load_ndf(CKPT, category="mug")
    cfg = TransferConfig(n_pairs=2, n_inits=2, n_iters=2, n_query=50, seed=0, diagnose=True)
    result = transfer_errors(ndf, unseen_mugs, "handle", scene_cfg, cfg)
    assert len(result["diagnosis"]) == 2
    for err, diag in zip(result["errors_m"], result["diagnosis"]):
        # the miss turned into B's frame keeps its length; the losses are the objective's (>= 0)
        assert np.linalg.norm(diag["error_in_object_m"]) == pytest.approx(err, rel=1e-6, abs=1e-9)
        assert diag["found_loss"] >= 0 and diag["true_loss"] >= 0 and diag["from_truth_drift_m"] >= 0
