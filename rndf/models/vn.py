"""Vector Neuron layers (Deng et al. 2021) on features laid out as (..., 3, C).

The vector axis sits before the channel axis so that a VN linear layer is one matmul over the
last (contiguous) dimension. Every layer here commutes with a rotation applied to the vector axis.
"""

from __future__ import annotations

import torch
from torch import nn

EPS = 1e-6


class VNLinear(nn.Module):
    """Mixes channels, never vector components: (..., 3, C_in) -> (..., 3, C_out)."""

    def __init__(self, c_in: int, c_out: int, zero_init: bool = False, gain: float = 1.0):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(c_out, c_in))
        if zero_init:
            nn.init.zeros_(self.weight)
        else:
            # torch's default (std 1 / sqrt(3 fan_in)) shrinks features by sqrt(3) per layer;
            # gain sqrt(3) preserves their scale through depth
            nn.init.kaiming_uniform_(self.weight, a=5**0.5)
            with torch.no_grad():
                self.weight.mul_(gain)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.nn.functional.linear(x, self.weight)


class VNLeakyReLU(nn.Module):
    """Leaky ReLU with a learned direction d = U x per channel.

    out = x - (1 - a) [<x, d> < 0] <x, d> / (|d|^2 + eps) d, i.e. a*x + (1-a)*(x projected off
    d where it points against d).
    """

    def __init__(self, channels: int, negative_slope: float = 0.2, gain: float = 1.0):
        super().__init__()
        self.direction = VNLinear(channels, channels, gain=gain)
        self.slope = negative_slope

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.with_direction(x, self.direction(x))

    def with_direction(self, x: torch.Tensor, d: torch.Tensor) -> torch.Tensor:
        """The activation for a direction computed elsewhere (e.g. folded into a linear layer)."""
        dot = (x * d).sum(-2, keepdim=True)
        dnorm = (d * d).sum(-2, keepdim=True)
        coef = torch.where(dot < 0, dot / (dnorm + EPS), torch.zeros_like(dot))
        return x - (1.0 - self.slope) * coef * d


class VNResnetBlock(nn.Module):
    """relu -> linear -> relu -> linear (zero-initialised), plus a linear shortcut."""

    def __init__(self, c_in: int, c_out: int, c_hidden: int | None = None,
                 negative_slope: float = 0.2, gain: float = 1.0):
        super().__init__()
        c_hidden = c_hidden or min(c_in, c_out)
        self.act0 = VNLeakyReLU(c_in, negative_slope, gain)
        self.fc0 = VNLinear(c_in, c_hidden, gain=gain)
        self.act1 = VNLeakyReLU(c_hidden, negative_slope, gain)
        self.fc1 = VNLinear(c_hidden, c_out, zero_init=True)
        self.shortcut = VNLinear(c_in, c_out, gain=gain) if c_in != c_out else nn.Identity()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.shortcut(x) + self.fc1(self.act1(self.fc0(self.act0(x))))


class VNAttentionPool(nn.Module):
    """Softmax-weighted mean over points with rotation-invariant weights, per channel.

    Mean pooling of a centred cloud cancels every feature that is (piecewise) linear in the
    points, so a VN-PointNet latent starts as ~1e-4 of the input and carries mostly sampling
    noise. Weights computed from invariants <h, W h> let a channel average over a part of the
    cloud (a handle, a rim) instead, whose mean does not cancel. Zero-initialised scores make it
    exactly mean pooling at the start. (..., N, 3, C) -> (..., 3, C).
    """

    def __init__(self, channels: int, hidden: int | None = None):
        super().__init__()
        hidden = hidden or channels
        self.invariant = VNLinear(channels, channels)
        self.score = nn.Sequential(nn.Linear(channels, hidden), nn.ReLU(), nn.Linear(hidden, channels))
        nn.init.zeros_(self.score[-1].weight)
        nn.init.zeros_(self.score[-1].bias)

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        s = (h * self.invariant(h)).sum(-2)                          # (..., N, C), invariant
        s = s / s.abs().mean(dim=(-2, -1), keepdim=True).clamp_min(1e-12)  # scale-free logits
        w = torch.softmax(self.score(s), dim=-2)                     # over the N points
        return (h * w[..., None, :]).sum(-3)


def vn_mean_pool(x: torch.Tensor, dim: int) -> torch.Tensor:
    return x.mean(dim=dim)
