"""Neural Descriptor Field: VN-PointNet encoder, rotation-invariant SDF decoder, descriptors.

Shapes: points (B, N, 3), query (B, M, 3), latent (B, 3, L), descriptors (B, M, D).
Translation equivariance comes from centring both on the cloud mean; rotation equivariance from
the VN encoder (Z -> R Z) and the invariant decoder input. With `normalize_scale` the centred cloud
is also divided by its RMS radius (queries too, and the SDF is predicted in those units), which
makes descriptors invariant to object size; otherwise coordinates are multiplied by
`input_scale` (10 in the reference).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from rndf.models.vn import VNAttentionPool, VNLeakyReLU, VNLinear, VNResnetBlock
from rndf.settings import NDFConfig


def knn_edge_features(x: torch.Tensor, k: int, normalize: bool = False) -> torch.Tensor:
    """(B, N, 3) -> (B, N, k, 3, 3): [x_j - x_i, x_i, x_j x x_i] over the k nearest neighbours j.

    With `normalize` the offset and cross-product channels are divided by the cloud's mean edge
    length (rotation invariant), so that they are as large as the position channel: otherwise the
    position dominates every feature, which is then nearly linear in it and cancels in the mean
    pooling of a centred cloud."""
    with torch.no_grad():
        d = torch.cdist(x, x)
        idx = d.topk(k, dim=-1, largest=False).indices      # (B, N, k), includes i itself
    b = torch.arange(x.shape[0], device=x.device)[:, None, None]
    nbr = x[b, idx]                                         # (B, N, k, 3)
    centre = x[:, :, None, :].expand_as(nbr)
    offset, cross = nbr - centre, torch.cross(nbr, centre, dim=-1)
    if normalize:
        scale = offset.norm(dim=-1).mean(dim=(1, 2))[:, None, None, None].clamp_min(1e-8)
        offset, cross = offset / scale, cross / scale
    feats = torch.stack([offset, centre, cross], dim=-1)
    return feats                                            # vector axis -2, channel axis -1


class VNPointNetEncoder(nn.Module):
    def __init__(self, cfg: NDFConfig):
        super().__init__()
        c, slope, gain = cfg.encoder_width, cfg.vn_slope, cfg.init_gain
        self.k = cfg.knn
        self.edge_normalize = cfg.edge_normalize
        self.conv_in = VNLinear(3 if self.k else 1, c, gain=gain)
        self.act_in = VNLeakyReLU(c, slope, gain)
        self.fc_in = VNLinear(c, 2 * c, gain=gain)
        self.blocks = nn.ModuleList([VNResnetBlock(2 * c, c, negative_slope=slope, gain=gain)
                                     for _ in range(cfg.n_blocks)])
        self.act_out = VNLeakyReLU(2 * c, slope, gain)
        if cfg.pooling not in ("mean", "attention"):
            raise ValueError(f"model.pooling must be 'mean' or 'attention', not {cfg.pooling!r}")
        self.pool = VNAttentionPool(2 * c) if cfg.pooling == "attention" else None
        self.fc_out = VNLinear(2 * c, cfg.latent_dim, gain=gain)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.k:
            edges = knn_edge_features(x, min(self.k, x.shape[1]), self.edge_normalize)  # (B, N, k, 3, 3)
            # the activation's direction U (W e) is linear in the 3 edge channels: fold U W into
            # one 3-channel map instead of a C x C product on every edge (identical result)
            folded = self.act_in.direction.weight @ self.conv_in.weight
            h = self.act_in.with_direction(self.conv_in(edges), torch.nn.functional.linear(edges, folded))
            h = h.mean(dim=2)
        else:
            h = self.act_in(self.conv_in(x[..., None]))
        h = self.fc_in(h)                                   # (B, N, 3, 2c)
        for block in self.blocks:
            h = block(h)                                    # (B, N, 3, c)
            h = torch.cat([h, h.mean(dim=1, keepdim=True).expand_as(h)], dim=-1)
        if self.pool is None:                               # the reference: pool, then activate
            return self.fc_out(self.act_out(h.mean(dim=1)))  # (B, 3, L)
        # attention weights come from per-point invariants, so activate each point first
        return self.fc_out(self.pool(self.act_out(h)))


PART_BASIS = 16   # equivariant basis vectors of the offset part head


class SDFDecoder(nn.Module):
    """s(x, Z) = ResNet([<x, Z>, |x|^2, <Z, W Z>]) with every layer's activation kept."""

    def __init__(self, cfg: NDFConfig):
        super().__init__()
        L, H = cfg.latent_dim, cfg.decoder_width
        # |x|^2 is a shortcut: a field of the distance to the cloud's centre reconstructs a cup
        # roughly but is blind to direction, so every rotation of a query set about the centre
        # matches equally well. Without it the decoder must get direction from <x, z_i>.
        self.radial = cfg.radial_input
        self.z_inv = VNLinear(L, L)
        self.fc_in = nn.Linear(2 * L + int(self.radial), H)
        self.blocks = nn.ModuleList([nn.ModuleList([nn.Linear(H, H), nn.Linear(H, H)])
                                     for _ in range(cfg.n_blocks)])
        for _, fc1 in self.blocks:
            nn.init.zeros_(fc1.weight)
        self.fc_out = nn.Linear(H, 1)
        # canonical coordinates of the query (rotation invariant, so an invariant head can predict
        # them): a training signal, and part of the descriptor when canonical_descriptor_weight > 0
        self.canonical = nn.Linear(H, 3) if cfg.canonical_head else None
        # distance from the query to each of the category's semantic frames (handle, rim, ...),
        # in model units (the distance head is trained clipped, the offset head not): invariant,
        # and zero at a part wherever it sits
        self.part_k, self.part, self.part_basis = cfg.part_head, None, None
        if cfg.part_head > 0 and not cfg.part_offset:
            self.part = nn.Linear(H, cfg.part_head)
        elif cfg.part_head > 0:
            # An invariant head regressing |c - x| must build a cone out of ReLUs and smooths its
            # tip (measured on the container's floor: ~2 cm predicted at the centre, its minimum
            # ~1 cm off). Here the offset c - x is sum_j a_j(x) b_j + a_0(x) x with invariant
            # coefficients a from the last activation and equivariant basis vectors b = W Z: with
            # constant a (a_0 = -1, its start) it is exactly linear in x, and its norm a sharp cone.
            self.part_basis = VNLinear(L, PART_BASIS)
            self.part = nn.Linear(H, cfg.part_head * (PART_BASIS + 1))
            with torch.no_grad():
                self.part.weight.zero_()
                self.part.bias.zero_()
                self.part.bias.view(cfg.part_head, PART_BASIS + 1)[:, -1] = -1.0
        self.descriptor_dim = 2 * L + int(self.radial) + H * (cfg.n_blocks + 1)

    def latent_invariant(self, z: torch.Tensor) -> torch.Tensor:
        """<z_i, (W z)_i>: (B, 3, L) -> (B, L), the same for every query."""
        return (z * self.z_inv(z)).sum(1)

    def part_offsets(self, last: torch.Tensor, q: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """(B, M, K, 3) offsets from queries `q` (B, M, 3, model units) to the K semantic frames, from
        the ReLU'd last activation (B, M, H) and the latent z (B or 1, 3, L); needs part_offset."""
        B, M, _ = q.shape
        coef = self.part(last).view(B, M, self.part_k, PART_BASIS + 1)
        basis = self.part_basis(z).expand(B, -1, -1)                       # (B, 3, P)
        return torch.einsum("bmkp,bdp->bmkd", coef[..., :-1], basis) + coef[..., -1:] * q[:, :, None, :]

    def part_distances(self, last: torch.Tensor, q: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
        """(B, M, K) distances (model units) from the queries to the K semantic frames."""
        if self.part_basis is None:
            return self.part(last)
        # eps: the norm's gradient stays finite at a frame
        return (self.part_offsets(last, q, z).square().sum(-1) + 1e-12).sqrt()

    def trunk(self, h: torch.Tensor) -> list[torch.Tensor]:
        """The first layer's output h and the output of every ResNet block after it."""
        acts = [h]
        for fc0, fc1 in self.blocks:
            h = h + fc1(torch.relu(fc0(torch.relu(h))))
            acts.append(h)
        return acts

    def forward(self, q: torch.Tensor, z: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        xz = torch.einsum("bmd,bdl->bml", q, z)
        inv = self.latent_invariant(z)                     # (B, L)
        radial = [(q * q).sum(-1, keepdim=True)] if self.radial else []
        feats = torch.cat([xz, *radial, inv[:, None, :].expand(-1, q.shape[1], -1)], dim=-1)
        acts = [feats, *self.trunk(self.fc_in(feats))]
        return self.fc_out(torch.relu(acts[-1]))[..., 0], acts


class NDF(nn.Module):
    def __init__(self, cfg: NDFConfig, category: str = ""):
        super().__init__()
        self.cfg = cfg
        self.category = category
        self.encoder = VNPointNetEncoder(cfg)
        self.decoder = SDFDecoder(cfg)
        # three equivariant vectors from the latent: the object's up axis, its heading axis and
        # the offset from the cloud's mean to the object's box centre (model units)
        self.frame_head = VNLinear(cfg.latent_dim, 3) if cfg.frame_head else None
        if cfg.canonical_descriptor_weight > 0 and not cfg.canonical_head:
            raise ValueError("model.canonical_descriptor_weight > 0 needs model.canonical_head=true")
        if cfg.part_descriptor_weight > 0 and cfg.part_head <= 0:
            raise ValueError("model.part_descriptor_weight > 0 needs model.part_head > 0")
        if cfg.part_offset and cfg.part_head <= 0:
            raise ValueError("model.part_offset=true needs model.part_head > 0")

    @property
    def descriptor_dim(self) -> int:
        return (self.decoder.descriptor_dim + (3 if self.cfg.canonical_descriptor_weight > 0 else 0)
                + (self.cfg.part_head if self.cfg.part_descriptor_weight > 0 else 0))

    def frame(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(centre (B, 1, 3), unit (B, 1, 1)): model coordinates are (x - centre) / unit."""
        centre = points.mean(dim=1, keepdim=True)
        if self.cfg.normalize_scale:
            unit = ((points - centre) ** 2).sum(-1).mean(-1).sqrt()[:, None, None].clamp_min(1e-4)
        else:
            unit = torch.full_like(centre[..., :1], 1.0 / self.cfg.input_scale)
        return centre, unit

    def encode(self, points: torch.Tensor) -> "Encoded":
        centre, unit = self.frame(points)
        z = self.encoder((points - centre) / unit)
        if self.cfg.normalize_latent:
            # Mean pooling of a centred cloud cancels everything in the point features that is
            # (piecewise) linear in the points, so a fresh VN-PointNet's latent is ~1e-5 of the
            # query coordinates and the decoder learns a radial function of |x|^2 that ignores
            # Z (measured: per-vector norm 4e-5 at init, 4e-3 after 1250 steps). Dividing by
            # the RMS vector norm, a rotation-invariant scalar, keeps Z -> R Z and makes
            # <x, z_i> O(1) from the first step.
            z = z / z.square().sum(1, keepdim=True).mean(-1, keepdim=True).sqrt().clamp_min(1e-12)
        return Encoded(z, centre, unit)

    def decode(self, enc: "Encoded", query: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        return self.decoder(enc.model_coords(query), enc.latent)

    def object_frame(self, enc: "Encoded") -> torch.Tensor:
        """(B, 3, 3): columns up axis, heading axis, centre offset, predicted from the latent."""
        if self.frame_head is None:
            raise RuntimeError("this NDF has no frame head (model.frame_head=false)")
        return self.frame_head(enc.latent)

    def canonical_from(self, acts: list[torch.Tensor]) -> torch.Tensor:
        """(B, M, 3) predicted canonical coordinates of the queries whose activations are `acts`."""
        if self.decoder.canonical is None:
            raise RuntimeError("this NDF has no canonical head (model.canonical_head=false)")
        return self.decoder.canonical(torch.relu(acts[-1]))

    def part_from(self, enc: "Encoded", query: torch.Tensor, acts: list[torch.Tensor]) -> torch.Tensor:
        """(B, M, K) predicted distances (model units) from the queries (world, B, M, 3) whose
        activations are `acts` to the K semantic frames."""
        if self.decoder.part is None:
            raise RuntimeError("this NDF has no part head (model.part_head=0)")
        return self.decoder.part_distances(torch.relu(acts[-1]), enc.model_coords(query), enc.latent)

    def part_offsets_from(self, enc: "Encoded", query: torch.Tensor, acts: list[torch.Tensor]) -> torch.Tensor:
        """(B, M, K, 3) predicted offsets (model units, world axes) from the queries to the K frames."""
        if self.decoder.part_basis is None:
            raise RuntimeError("this NDF's part head predicts distances only (model.part_offset=false)")
        return self.decoder.part_offsets(torch.relu(acts[-1]), enc.model_coords(query), enc.latent)

    def sdf(self, points: torch.Tensor, query: torch.Tensor) -> torch.Tensor:
        """Signed distance (metres) of each query point to the shape seen as `points`."""
        check_cloud(points)
        check_cloud(query, "query points", min_points=1)
        return self.sdf_from(self.encode(points), query)

    def sdf_from(self, enc: "Encoded", query: torch.Tensor) -> torch.Tensor:
        """`sdf` on an encoded cloud (negative inside, metres)."""
        s, _ = self.decode(enc, query)
        return s * enc.unit[..., 0]

    def descriptors_from(self, enc: "Encoded", query: torch.Tensor) -> torch.Tensor:
        _, acts = self.decode(enc, query)
        f = torch.cat(acts, dim=-1)
        f = f / f.norm(dim=-1, keepdim=True).clamp_min(1e-8)
        w = self.cfg.canonical_descriptor_weight
        if w > 0:
            # the canonical head is one more decoder layer; weighted so that its 3 numbers count
            # against the ~10^3 normalised activations in the L1 of localisation
            f = torch.cat([f, w * self.canonical_from(acts)], dim=-1)
        w = self.cfg.part_descriptor_weight
        if w > 0:
            f = torch.cat([f, w * self.part_from(enc, query, acts)], dim=-1)
        return f

    def descriptors(self, points: torch.Tensor, query: torch.Tensor) -> torch.Tensor:
        """f(x | P): concatenated decoder activations, L2-normalised per point, (B, M, D); with
        `canonical_descriptor_weight` > 0 followed by the weighted canonical-coordinate head, and with
        `part_descriptor_weight` > 0 by the weighted part-distance head."""
        check_cloud(points)
        check_cloud(query, "query points", min_points=1)
        return self.descriptors_from(self.encode(points), query)


@dataclass
class Encoded:
    latent: torch.Tensor   # (B, 3, L)
    centre: torch.Tensor   # (B, 1, 3)
    unit: torch.Tensor     # (B, 1, 1)

    def model_coords(self, points: torch.Tensor) -> torch.Tensor:
        """World points (B, M, 3) in this cloud's model coordinates: (x - centre) / unit."""
        return (points - self.centre) / self.unit

    def expand(self, n: int) -> "Encoded":
        """The same encoding repeated for n batch entries (B must be 1)."""
        return Encoded(self.latent.expand(n, -1, -1), self.centre.expand(n, -1, -1),
                       self.unit.expand(n, -1, -1))


def check_cloud(points: torch.Tensor, name: str = "point cloud", min_points: int = 8) -> None:
    """Refuse clouds the encoder cannot use, naming the problem."""
    from rndf.errors import RndfError

    if points.ndim != 3 or points.shape[-1] != 3:
        raise RndfError(f"{name}: expected shape (B, N, 3), got {tuple(points.shape)}")
    if points.shape[1] < min_points:
        raise RndfError(f"{name}: {points.shape[1]} points; at least {min_points} are needed "
                        "(is the object in view and segmented?)")
    if not torch.isfinite(points).all():
        raise RndfError(f"{name}: contains NaN or infinite coordinates")
