"""The fused localisation objective equals the plain descriptor L1, value and gradient."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rndf.inference.objective import DescriptorMatch
from rndf.inference.so3 import so3_exp
from rndf.models import NDF, NDFConfig


@pytest.mark.parametrize("radial,canonical,part,offset", [(True, 0.0, 0.0, False), (False, 0.0, 0.0, False),
                                                         (False, 30.0, 0.0, False), (False, 30.0, 10.0, False),
                                                         (False, 0.0, 10.0, False), (True, 30.0, 10.0, True)])
def test_fused_objective_matches_descriptor_l1_and_its_gradient(radial, canonical, part, offset):
    torch.manual_seed(0)
    ndf = NDF(NDFConfig(encoder_width=16, latent_dim=24, decoder_width=32, n_blocks=3, knn=8,
                        normalize_scale=True, radial_input=radial, canonical_head=canonical > 0,
                        canonical_descriptor_weight=canonical, part_head=3 if part else 0,
                        part_descriptor_weight=part, part_offset=offset)).double().eval()
    for _, fc1 in ndf.decoder.blocks:       # zero-initialised in a fresh model: make them matter
        torch.nn.init.normal_(fc1.weight, std=0.1)
    if offset:                              # likewise the offset head (-x at the start)
        torch.nn.init.normal_(ndf.decoder.part.weight, std=0.1)
    rng = np.random.default_rng(0)
    cloud = torch.tensor(rng.normal(size=(1, 200, 3)) * 0.05)
    query = torch.tensor(rng.normal(size=(60, 3)) * 0.02)
    with torch.no_grad():
        enc = ndf.encode(cloud)
        target = ndf.descriptors_from(enc, (query + 0.01)[None])[0]
    objective = DescriptorMatch(ndf, enc, target)
    w0 = rng.normal(size=(5, 3))
    results = []
    for fused in (False, True):
        w = torch.tensor(w0, requires_grad=True)
        t = torch.full((5, 3), 0.004, dtype=torch.float64, requires_grad=True)
        X = query @ so3_exp(w).transpose(1, 2) + t[:, None, :]
        if fused:
            losses = objective(X)
        else:
            losses = (ndf.descriptors_from(enc.expand(5), X) - target).abs().mean(dim=(1, 2))
        (losses * torch.arange(1.0, 6.0, dtype=torch.float64)).sum().backward()
        results.append((losses.detach(), w.grad, t.grad))
    (l0, gw0, gt0), (l1, gw1, gt1) = results
    assert torch.allclose(l0, l1, rtol=1e-12, atol=0)
    assert torch.allclose(gw0, gw1, rtol=1e-9, atol=1e-15)
    assert torch.allclose(gt0, gt1, rtol=1e-9, atol=1e-15)
    assert gt0.abs().max() > 0


def test_surface_distance_term_matches_nearest_point_distances_and_is_rigid_invariant():
    from scipy.spatial.transform import Rotation

    from rndf.inference.objective import SurfaceDistanceMatch

    rng = np.random.default_rng(1)
    cloud = rng.normal(size=(300, 3)) * 0.05
    X = rng.normal(size=(4, 50, 3)) * 0.06
    target = rng.uniform(0.0, 0.15, size=50)
    term = SurfaceDistanceMatch(torch.tensor(cloud[None]), torch.tensor(target), clip=0.1)
    got = term(torch.tensor(X)).numpy()
    d = np.linalg.norm(X[:, :, None] - cloud[None, None], axis=-1).min(-1)
    assert np.allclose(got, np.abs(np.minimum(d, 0.1) - np.minimum(target, 0.1)).mean(-1), atol=1e-12)
    R, t = Rotation.random(random_state=2).as_matrix(), np.array([0.3, -1.0, 0.7])
    moved = SurfaceDistanceMatch(torch.tensor((cloud @ R.T + t)[None]), torch.tensor(target), clip=0.1)
    assert np.allclose(moved(torch.tensor(X @ R.T + t)).numpy(), got, atol=1e-12)
