"""Shared check: an NDF's descriptors, SDF and latent under random rigid motions."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation


def assert_se3_equivariant(ndf, P: torch.Tensor, X: torch.Tensor, n_motions: int,
                           rtol: float = 1e-4) -> None:
    """Descriptors and SDF of (R P + t, R X + t) equal those of (P, X), and Z -> R Z (float64)."""
    for seed in range(n_motions):
        R = torch.tensor(Rotation.random(random_state=seed).as_matrix())
        t = torch.tensor(np.random.default_rng(seed).uniform(-1, 1, 3))
        P2, X2 = P @ R.T + t, X @ R.T + t
        for f in (ndf.descriptors, ndf.sdf):
            a, b = f(P, X), f(P2, X2)
            assert ((a - b).norm() / a.norm()).item() < rtol
        za, zb = ndf.encode(P).latent, ndf.encode(P2).latent
        assert ((R @ za - zb).norm() / za.norm()).item() < rtol
