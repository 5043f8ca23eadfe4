"""NDF: exact SE(3) equivariance, no latent collapse, clear errors for unusable input."""

from __future__ import annotations

import pytest
import torch

from rndf.errors import RndfError
from rndf.models import NDF, NDFConfig
from tests.models.equivariance import assert_se3_equivariant

SMALL = NDFConfig(encoder_width=16, latent_dim=32, decoder_width=32, n_blocks=2, knn=8,
                  normalize_scale=True, normalize_latent=True)


def _cloud(seed: int, n: int = 200) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    # an anisotropic blob, so that clouds differ in shape, not only in noise
    return (torch.randn(1, n, 3, generator=g, dtype=torch.float64) * torch.tensor([0.05, 0.03, 0.08],
            dtype=torch.float64)) + 0.4


@pytest.mark.parametrize("cfg", [SMALL, NDFConfig(encoder_width=16, latent_dim=32, decoder_width=32,
                                                  n_blocks=2, knn=8, normalize_scale=False),
                                 NDFConfig(**{**SMALL.to_dict(), "radial_input": False}),
                                 NDFConfig(**{**SMALL.to_dict(), "radial_input": False,
                                              "pooling": "attention", "canonical_head": True}),
                                 NDFConfig(**{**SMALL.to_dict(), "radial_input": False, "pooling": "attention",
                                              "canonical_head": True, "frame_head": True,
                                              "canonical_descriptor_weight": 30.0}),
                                 NDFConfig(**{**SMALL.to_dict(), "radial_input": False, "pooling": "attention",
                                              "canonical_head": True, "canonical_descriptor_weight": 30.0,
                                              "part_head": 3, "part_descriptor_weight": 30.0}),
                                 NDFConfig(**{**SMALL.to_dict(), "part_head": 2, "part_descriptor_weight": 30.0,
                                              "part_offset": True})],
                         ids=["reference", "unnormalised", "no_radial", "attention", "training_aids", "part_head",
                              "part_offset"])
def test_descriptors_sdf_and_latent_are_se3_equivariant(cfg):
    torch.manual_seed(0)
    ndf = NDF(cfg).double().eval()
    for p in ndf.parameters():   # an "untrained" model with non-trivial weights everywhere
        p.data.add_(0.1 * torch.randn_like(p))
    P, X = _cloud(0), _cloud(1, 100)
    assert_se3_equivariant(ndf, P, X, n_motions=3)


def test_attention_pooling_starts_as_mean_pooling_and_can_select_a_part():
    torch.manual_seed(0)
    ndf = NDF(NDFConfig(**{**SMALL.to_dict(), "pooling": "attention"})).double()
    h = torch.randn(2, 50, 3, 8, dtype=torch.float64)
    pool = torch.nn.Module.get_submodule(ndf, "encoder.pool").__class__(8).double()
    assert torch.allclose(pool(h), h.mean(1))
    torch.nn.init.normal_(pool.score[-1].weight, std=5.0)
    w_sel = pool(h)
    assert not torch.allclose(w_sel, h.mean(1), atol=1e-3)


def test_canonical_head_predicts_an_invariant():
    torch.manual_seed(0)
    ndf = NDF(NDFConfig(**{**SMALL.to_dict(), "canonical_head": True})).double()
    P, X = _cloud(0), _cloud(1, 40)
    R = torch.linalg.qr(torch.randn(3, 3, dtype=torch.float64))[0]
    R = R * torch.sign(torch.det(R))
    c1 = ndf.canonical_from(ndf.decode(ndf.encode(P), X)[1])
    c2 = ndf.canonical_from(ndf.decode(ndf.encode(P @ R.T), X @ R.T)[1])
    assert c1.shape == (1, 40, 3) and torch.allclose(c1, c2, atol=1e-9)
    with pytest.raises(RuntimeError, match="no canonical head"):
        NDF(SMALL).canonical_from([torch.zeros(1, 1, 32)])


def test_canonical_descriptor_weight_appends_the_weighted_head():
    torch.manual_seed(0)
    cfg = NDFConfig(**{**SMALL.to_dict(), "canonical_head": True, "canonical_descriptor_weight": 30.0})
    ndf = NDF(cfg).double()
    P, X = _cloud(0), _cloud(1, 20)
    d = ndf.descriptors(P, X)
    assert d.shape[-1] == ndf.descriptor_dim == ndf.decoder.descriptor_dim + 3
    c = ndf.canonical_from(ndf.decode(ndf.encode(P), X)[1])
    assert torch.allclose(d[..., -3:], 30.0 * c)
    assert torch.allclose(d[..., :-3].norm(dim=-1), torch.ones(1, 20, dtype=torch.float64))
    with pytest.raises(ValueError, match="canonical_head=true"):
        NDF(NDFConfig(**{**SMALL.to_dict(), "canonical_descriptor_weight": 1.0}))


def test_part_descriptor_weight_appends_the_weighted_part_distances_after_the_canonical_head():
    torch.manual_seed(0)
    cfg = NDFConfig(**{**SMALL.to_dict(), "canonical_head": True, "canonical_descriptor_weight": 30.0,
                       "part_head": 2, "part_descriptor_weight": 10.0})
    ndf = NDF(cfg).double()
    P, X = _cloud(0), _cloud(1, 20)
    d = ndf.descriptors(P, X)
    assert d.shape[-1] == ndf.descriptor_dim == ndf.decoder.descriptor_dim + 3 + 2
    enc = ndf.encode(P)
    acts = ndf.decode(enc, X)[1]
    assert torch.allclose(d[..., -2:], 10.0 * ndf.part_from(enc, X, acts))
    assert torch.allclose(d[..., -5:-2], 30.0 * ndf.canonical_from(acts))
    # a head that only trains (weight 0) leaves the descriptor as it was
    quiet = NDF(NDFConfig(**{**cfg.to_dict(), "part_descriptor_weight": 0.0})).double()
    assert quiet.descriptor_dim == ndf.decoder.descriptor_dim + 3
    with pytest.raises(ValueError, match="part_head > 0"):
        NDF(NDFConfig(**{**SMALL.to_dict(), "part_descriptor_weight": 1.0}))
    with pytest.raises(RuntimeError, match="no part head"):
        NDF(SMALL).part_from(enc, X, [torch.zeros(1, 1, 32)])
    with pytest.raises(RuntimeError, match="part_offset=false"):
        ndf.part_offsets_from(enc, X, acts)


def test_offset_part_head_starts_at_the_cloud_centre_and_can_hold_a_sharp_cone():
    torch.manual_seed(0)
    ndf = NDF(NDFConfig(**{**SMALL.to_dict(), "part_head": 1, "part_offset": True})).double()
    P, X = _cloud(0), _cloud(1, 30)
    enc = ndf.encode(P)
    acts = ndf.decode(enc, X)[1]
    q = (X - enc.centre) / enc.unit
    # a fresh head: offset -x (to the cloud's mean), its norm the query's distance from there
    assert torch.allclose(ndf.part_offsets_from(enc, X, acts)[:, :, 0], -q)
    assert torch.allclose(ndf.part_from(enc, X, acts)[..., 0], q.norm(dim=-1))
    # constant coefficients on the basis put the frame at a point c(Z): exactly a cone about it,
    # which moves with the cloud
    with torch.no_grad():
        ndf.decoder.part.weight.zero_()
        ndf.decoder.part.bias[:3] = torch.tensor([0.5, -0.2, 0.1])
    c = ndf.decoder.part_basis(enc.latent)[..., :3] @ torch.tensor([0.5, -0.2, 0.1], dtype=torch.float64)
    assert torch.allclose(ndf.part_from(enc, X, acts)[..., 0], (q - c[:, None, :]).norm(dim=-1))
    with pytest.raises(ValueError, match="part_offset=true needs"):
        NDF(NDFConfig(**{**SMALL.to_dict(), "part_offset": True}))


def test_offset_part_head_vectors_rotate_with_the_object():
    torch.manual_seed(0)
    ndf = NDF(NDFConfig(**{**SMALL.to_dict(), "part_head": 2, "part_offset": True})).double().eval()
    for p in ndf.parameters():   # non-trivial coefficients, basis and trunk
        p.data.add_(0.1 * torch.randn_like(p))
    P, X = _cloud(0), _cloud(1, 40)
    R = torch.linalg.qr(torch.randn(3, 3, dtype=torch.float64))[0]
    R = R * torch.sign(torch.det(R))
    t = torch.tensor([0.3, -0.1, 0.2], dtype=torch.float64)

    def offsets(points, query):
        enc = ndf.encode(points)
        return ndf.part_offsets_from(enc, query, ndf.decode(enc, query)[1])

    v, v_moved = offsets(P, X), offsets(P @ R.T + t, X @ R.T + t)
    assert v.abs().max() > 0.1 and (v - (-(X - P.mean(1, keepdim=True)) / ndf.frame(P)[1])[:, :, None]).abs().max() > 1e-3
    assert torch.allclose(v_moved, v @ R.T, atol=1e-9)


def test_frame_head_is_equivariant():
    torch.manual_seed(0)
    ndf = NDF(NDFConfig(**{**SMALL.to_dict(), "frame_head": True, "pooling": "attention"})).double()
    P = _cloud(0)
    R = torch.linalg.qr(torch.randn(3, 3, dtype=torch.float64))[0]
    R = R * torch.sign(torch.det(R))
    f1, f2 = ndf.object_frame(ndf.encode(P)), ndf.object_frame(ndf.encode(P @ R.T + 0.3))
    assert f1.shape == (1, 3, 3) and torch.allclose(R @ f1, f2, atol=1e-9)


def test_latents_of_different_clouds_differ_with_knn_features():
    torch.manual_seed(0)
    ndf = NDF(SMALL).double()
    za, zb = ndf.encode(_cloud(0)).latent, ndf.encode(_cloud(5) * 1.3).latent
    assert za.abs().max() > 0
    assert (za - zb).norm() / za.norm() > 1e-2


def test_fresh_latent_is_tiny_unless_normalised():
    # mean pooling cancels what is linear in the centred points: the raw latent is orders of
    # magnitude below the query coordinates, which is why the default model normalises it
    torch.manual_seed(0)
    raw = NDF(NDFConfig(**{**SMALL.to_dict(), "normalize_latent": False})).double()
    torch.manual_seed(0)
    normed = NDF(SMALL).double()
    z_raw, z = raw.encode(_cloud(0)).latent, normed.encode(_cloud(0)).latent
    assert z_raw.norm(dim=1).mean() < 1e-2
    assert torch.allclose(z.square().sum(1).mean(), torch.tensor(1.0, dtype=torch.float64))
    assert torch.allclose(z, z_raw / z_raw.square().sum(1).mean().sqrt())


def test_per_point_first_layer_nearly_collapses_as_design_warns():
    raw = {**SMALL.to_dict(), "normalize_latent": False}
    torch.manual_seed(0)
    knn = NDF(NDFConfig(**raw)).double()
    torch.manual_seed(0)
    per_point = NDF(NDFConfig(**{**raw, "knn": 0})).double()
    ratio = per_point.encode(_cloud(0)).latent.norm() / knn.encode(_cloud(0)).latent.norm()
    assert ratio < 0.05, "mean pooling of nearly linear per-point features of a centred cloud ~ 0"


def test_descriptor_dimension_matches_the_paper_at_paper_size():
    assert NDF(NDFConfig()).descriptor_dim == 2049


@pytest.mark.parametrize("points, message", [
    (torch.zeros(1, 0, 3), "0 points"),
    (torch.zeros(1, 1, 3), "1 points"),
    (torch.full((1, 50, 3), float("nan")), "NaN"),
    (torch.zeros(50, 3), "expected shape"),
])
def test_unusable_clouds_are_refused(points, message):
    ndf = NDF(SMALL)
    with pytest.raises(RndfError, match=message):
        ndf.descriptors(points, torch.zeros(1, 4, 3))
