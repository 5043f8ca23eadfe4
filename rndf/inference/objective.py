"""The localisation objective, fused: |f(T X | P) - Z|_1 for several poses of one query set.

`DescriptorMatch(ndf, enc, target)(X)` returns, for query sets X (K, M, 3) in world metres, the
same values and gradients as

    (ndf.descriptors_from(enc.expand(K), X) - target).abs().mean(dim=(1, 2))

without building the (K, M, D) descriptor tensor and its autograd graph (D = 2049 at paper size;
the concatenation, normalisation and L1 were most of a localisation iteration's time). Two things
make it cheaper:

- the decoder's first layer is folded with the fixed latent: fc_in([X Z, |X|^2, inv]) =
  X (Z W_xz^T) + |X|^2 w + (inv W_inv^T + b), a 3 x H product per query instead of (2L+1) x H;
- the L2 normalisation and the L1 have a closed-form gradient (below), computed part by part, so
  autograd only sees the decoder's layers.

For f = concat(parts), n = |f|, s = sign(f / n - Z): d|f/n - Z|_1 / df = (s - (s . f/n) f/n) / n.

With `model.canonical_descriptor_weight` w > 0 the descriptor ends in w times the canonical head's
output (3 numbers per query, not normalised), and with `model.part_descriptor_weight` > 0 in the
weighted part head's (one distance per semantic frame, from an offset vector with `part_offset`); their L1
is left to autograd, they are small.
"""

from __future__ import annotations

import torch

from rndf.models.ndf import NDF, Encoded


class _NormalisedL1(torch.autograd.Function):
    """losses (K,) = mean over (M, D) of |concat(parts, const) / n - target|, n = |concat(...)|.

    `const` (L,) is a part that is the same for every query (the latent's invariant); it enters
    the norm and the loss but has no gradient.
    """

    @staticmethod
    def forward(ctx, targets, const, const_target, denom, *parts):
        n2 = sum(torch.linalg.vector_norm(p, dim=-1) ** 2 for p in parts) + const.square().sum()
        n = n2.sqrt().clamp_min(1e-8)                                  # (K, M)
        inv_n = n.reciprocal()[..., None]
        l1 = torch.zeros_like(n)
        dot = torch.zeros_like(n)                                      # s . f (before / n)
        signs = []
        for p, t in zip(parts, targets):
            r = p * inv_n
            r.sub_(t)
            l1 += torch.linalg.vector_norm(r, ord=1, dim=-1)
            s = r.sign_()
            dot += torch.linalg.vecdot(s, p)
            signs.append(s)
        r = const * inv_n
        r.sub_(const_target)
        l1 += torch.linalg.vector_norm(r, ord=1, dim=-1)
        dot += r.sign_() @ const
        ctx.save_for_backward(n, dot, *parts, *signs)
        ctx.denom = denom
        return l1.sum(-1) / denom

    @staticmethod
    def backward(ctx, grad_losses):
        n, dot, *rest = ctx.saved_tensors
        k = len(rest) // 2
        parts, signs = rest[:k], rest[k:]
        g = grad_losses[:, None] / ctx.denom                           # (K, 1)
        a = (g / n)[..., None]                                         # coefficient of s
        b = (g * dot / n.pow(3))[..., None]                            # coefficient of f
        grads = [torch.addcmul(s * a, p, b, value=-1.0) for p, s in zip(parts, signs)]
        return (None, None, None, None, *grads)


class DescriptorMatch:
    """L1 descriptor distance to `target` (M, D) of posed query sets on one encoded cloud."""

    def __init__(self, ndf: NDF, enc: Encoded, target: torch.Tensor):
        dec = ndf.decoder
        z = enc.latent[:1]
        L = z.shape[-1]
        W, bias = dec.fc_in.weight, dec.fc_in.bias
        r = int(dec.radial)                                            # the |x|^2 input, or none
        with torch.no_grad():
            self.z = z[0].detach()                                     # (3, L)
            self.inv = dec.latent_invariant(z)[0].detach()             # (L,)
            self.zw = self.z @ W[:, :L].T                              # (3, H)
            self.w_q2 = W[:, L].detach() if r else None                # (H,)
            self.c0 = self.inv @ W[:, L + r:].T + bias                 # (H,)
        self.trunk = dec.trunk
        self.encoded = enc
        self.centre, self.unit = enc.centre[:1], enc.unit[:1]
        H = W.shape[0]
        # the weighted heads that end the descriptor, in its order: (weight, head(last, q), width)
        heads = []
        if ndf.cfg.canonical_descriptor_weight > 0:
            heads.append((ndf.cfg.canonical_descriptor_weight, lambda last, q: dec.canonical(last), 3))
        if ndf.cfg.part_descriptor_weight > 0:
            heads.append((ndf.cfg.part_descriptor_weight,
                          lambda last, q: dec.part_distances(last, q, self.z[None]), ndf.cfg.part_head))
        self.heads = [(float(w), head) for w, head, _ in heads]
        act_sizes = [L] + [1] * r + [L] + [H] * (len(dec.blocks) + 1)
        n_act = len(act_sizes)
        pieces = torch.split(target, act_sizes + [width for _, _, width in heads], dim=-1)
        self.t_heads = pieces[n_act:]
        pieces = pieces[:n_act]
        self.t_inv = pieces[1 + r]
        self.targets = (*pieces[:1 + r], *pieces[2 + r:])
        self.descriptor_dim = ndf.descriptor_dim

    def __call__(self, X: torch.Tensor) -> torch.Tensor:
        """(K, M, 3) world points -> (K,) losses, differentiable with respect to X."""
        q = (X - self.centre) / self.unit
        h = q @ self.zw + self.c0
        parts = [q @ self.z]
        if self.w_q2 is not None:
            q2 = (q * q).sum(-1, keepdim=True)
            h = h + q2 * self.w_q2
            parts.append(q2)
        parts.extend(self.trunk(h))
        denom = float(X.shape[1] * self.descriptor_dim)
        losses = _NormalisedL1.apply(self.targets, self.inv, self.t_inv, denom, *parts)
        if self.heads:
            last = torch.relu(parts[-1])
            for (weight, head), t in zip(self.heads, self.t_heads):
                losses = losses + (weight * head(last, q) - t).abs().sum(dim=(1, 2)) / denom
        return losses


class SurfaceDistanceMatch:
    """Mean |d(X) - d*| of posed query sets, d(x) the distance from x to the nearest cloud point.

    The NDF's descriptors saturate away from the surface (the SDF is learned clipped), so a
    query set can slide off an object into free space at almost no descriptor cost. The
    distances of the demo's query points to the demo cloud (`target` (M,), metres) pin the set
    to the surface at the distances it had there; the term is invariant to rigid motions, like
    the descriptors. Distances are clipped at `clip` metres (both sides) so that one far point
    does not dominate."""

    def __init__(self, points: torch.Tensor, target: torch.Tensor, clip: float = 0.1):
        from scipy.spatial import cKDTree

        self.points = points[0].detach()                               # (N, 3)
        self.tree = cKDTree(self.points.double().cpu().numpy())
        self.clip = float(clip)
        self.target = target.to(points.dtype).clamp_max(self.clip)      # (M,)

    def __call__(self, X: torch.Tensor) -> torch.Tensor:
        # the nearest point is found outside autograd (a k-d tree, not a K x M x N distance
        # matrix); the distance to it carries the gradient, as the minimum's would
        _, idx = self.tree.query(X.detach().reshape(-1, 3).double().cpu().numpy())
        nearest = self.points[torch.as_tensor(idx, device=X.device)].reshape(X.shape)
        d = (X - nearest).norm(dim=-1)                                   # (K, M)
        return (d.clamp_max(self.clip) - self.target).abs().mean(dim=-1)
