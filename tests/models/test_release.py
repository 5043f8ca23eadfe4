"""The committed release checkpoints: equivariant in float64 and no latent collapse after training."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh

from rndf.models import load_ndf
from rndf.objects.instance import list_instances
from tests.models.equivariance import assert_se3_equivariant

MODELS = Path(__file__).resolve().parents[2] / "models"
RELEASES = sorted(MODELS.glob("ndf_*.ckpt"))


def _surface(instance, n: int, seed: int) -> torch.Tensor:
    mesh = trimesh.load(instance.visual_path, force="mesh")
    pts, _ = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return torch.tensor(np.asarray(pts)[None], dtype=torch.float64)


@pytest.mark.skipif(not RELEASES, reason="no release checkpoints committed yet")
@pytest.mark.parametrize("path", RELEASES, ids=lambda p: p.stem)
def test_trained_release_is_se3_equivariant_and_its_latents_differ(path, objects_dir):
    ndf = load_ndf(path, dtype=torch.float64)
    instances = list_instances(objects_dir / ndf.category)
    P = _surface(instances[0], 800, 0)
    X = P[:, :200] + 0.01 * torch.tensor(np.random.default_rng(0).normal(size=(1, 200, 3)))
    assert_se3_equivariant(ndf, P, X, n_motions=2)
    other = _surface(instances[1], 800, 1)
    za, zb = ndf.encode(P).latent, ndf.encode(other).latent
    assert (za - zb).norm() / za.norm() > 1e-2, "latents of two instances must differ"
