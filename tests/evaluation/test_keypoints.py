"""A small keypoint-transfer run with the committed mug checkpoint (the gate, in miniature)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from rndf.evaluation.keypoints import TransferConfig, transfer_errors
from rndf.models import load_ndf
from rndf.objects.instance import list_instances

CKPT = Path(__file__).resolve().parents[2] / "models" / "ndf_mug.ckpt"


@pytest.mark.skipif(not CKPT.is_file(), reason="no committed mug checkpoint")
def test_mug_rim_transfers_between_instances_in_arbitrary_poses(objects_dir, scene_cfg):
    torch.set_num_threads(2)
    ndf = load_ndf(CKPT, category="mug")
    instances = list_instances(objects_dir / "mug")
    cfg = TransferConfig(n_pairs=3, n_iters=60, n_points=1000, seed=0)
    result = transfer_errors(ndf, instances, "rim", scene_cfg, cfg)
    # the rim centre is 4-6 cm from a mug's centroid: transfer must beat guessing the centroid
    assert result["n_pairs"] == 3
    assert result["median_m"] < 0.03, result["errors_m"]
    assert np.isfinite(result["seconds_per_pair"])
