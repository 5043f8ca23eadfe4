"""Energy-based refinement of a predicted relative pose (spec A3; never released by the authors).

The energy of a child placement scores the child's points, posed, by the descriptors they have
with respect to both objects: for each of M points x_i of the posed child cloud, the parent NDF's
descriptor F_A(x_i | P_A) concatenated with the child NDF's descriptor of the same point on the
child F_B(x_i | P_B). The child's own descriptors do not change when the child moves (the field
is SE(3)-equivariant), so only F_A depends on the pose, and they are computed once.

Architecture (spec Table 3): three dense layers 128 -> 128 -> 6 with swish on every point; their
mean over the points goes through one linear map to the scalar energy (the table stops at 6
features; a scalar energy needs that last map).

Refinement moves the child by a small rigid motion about its centroid, with translation t and
Euler angles r (the perturbations are small, spec A3), by gradient descent on the energy:

    t <- t - s_t tanh(a_t dE/dt / s_t),  r <- r - s_r tanh(a_r dE/dr / s_r)

The tanh bounds every step by s_t metres and s_r radians; the step gains a_t, a_r are learned with
the energy (log-parametrised, starting from the config values). The spec's fixed step sizes (10 for
translation, 20 for rotation) belong to its energy's scale; with a learned energy of arbitrary
scale, fixed large gains saturate the tanh from the first steps and stop the learning (measured).
The same update is unrolled (8 steps in training) so the energy is trained through it.
"""

from __future__ import annotations


import torch
from torch import nn

from rndf.models.ndf import NDF, Encoded
from rndf.settings import Dof, EBMConfig


class RelationEnergy(nn.Module):
    """E(posed child points) from per-point concatenated parent/child descriptors."""

    def __init__(self, cfg: EBMConfig, parent_dim: int, child_dim: int):
        super().__init__()
        self.cfg = cfg
        self.parent_dim, self.child_dim = parent_dim, child_dim
        self.point_mlp = nn.Sequential(
            nn.Linear(parent_dim + child_dim, cfg.hidden), nn.SiLU(),
            nn.Linear(cfg.hidden, cfg.hidden), nn.SiLU(),
            nn.Linear(cfg.hidden, cfg.features), nn.SiLU())
        self.out = nn.Linear(cfg.features, 1)
        nn.init.normal_(self.out.weight, std=0.1)
        self.log_gain = nn.Parameter(torch.log(torch.tensor([cfg.step_gain_translation, cfg.step_gain_rotation])))
        # per-dimension input standardisation, fitted once on the first training batch: normalised
        # descriptors vary by ~1e-2 across centimetres, too little for the energy's gradient to
        # learn from at a usual learning rate
        self.register_buffer("in_mean", torch.zeros(parent_dim + child_dim))
        self.register_buffer("in_std", torch.ones(parent_dim + child_dim))
        self.register_buffer("fitted", torch.zeros((), dtype=torch.bool))

    @torch.no_grad()
    def fit_input_scale(self, parent_desc: torch.Tensor, child_desc: torch.Tensor) -> None:
        x = torch.cat([parent_desc, child_desc], dim=-1).reshape(-1, self.parent_dim + self.child_dim)
        std = x.std(dim=0)
        self.in_mean.copy_(x.mean(dim=0))
        self.in_std.copy_(std.clamp_min(1e-3 * float(std.max()) + 1e-12))
        self.fitted.fill_(True)

    def forward(self, parent_desc: torch.Tensor, child_desc: torch.Tensor) -> torch.Tensor:
        """(B, M, D_A), (B, M, D_B) -> (B,) energies."""
        x = (torch.cat([parent_desc, child_desc], dim=-1) - self.in_mean) / self.in_std
        h = self.point_mlp(x)
        return self.out(h.mean(dim=1))[..., 0]


def euler_matrix(r: torch.Tensor) -> torch.Tensor:
    """(B, 3) x-y-z Euler angles -> (B, 3, 3) rotation R = Rz Ry Rx."""
    cx, cy, cz = torch.cos(r).unbind(-1)
    sx, sy, sz = torch.sin(r).unbind(-1)
    one, zero = torch.ones_like(cx), torch.zeros_like(cx)
    rx = torch.stack([one, zero, zero, zero, cx, -sx, zero, sx, cx], -1).view(-1, 3, 3)
    ry = torch.stack([cy, zero, sy, zero, one, zero, -sy, zero, cy], -1).view(-1, 3, 3)
    rz = torch.stack([cz, -sz, zero, sz, cz, zero, zero, zero, one], -1).view(-1, 3, 3)
    return rz @ ry @ rx


def move(points: torch.Tensor, pivot: torch.Tensor, t: torch.Tensor, r: torch.Tensor) -> torch.Tensor:
    """Rotate (B, M, 3) points by Euler angles r about `pivot` (B, 1, 3), then translate by t."""
    return (points - pivot) @ euler_matrix(r).transpose(1, 2) + pivot + t[:, None, :]


def motion_matrix(pivot: torch.Tensor, t: torch.Tensor, r: torch.Tensor) -> torch.Tensor:
    """(B, 4, 4) world transform of `move`."""
    R = euler_matrix(r)
    T = torch.eye(4, dtype=t.dtype, device=t.device).repeat(len(t), 1, 1)
    T[:, :3, :3] = R
    T[:, :3, 3] = pivot[:, 0] - (R @ pivot[:, 0, :, None])[..., 0] + t
    return T


DOFS = tuple(d.value for d in Dof)


class Refiner:
    """Gradient descent on the energy of the child's placement, differentiable when unrolled."""

    def __init__(self, energy: RelationEnergy, parent_ndf: NDF):
        self.energy, self.parent_ndf = energy, parent_ndf
        self.cfg = energy.cfg

    def energy_of(self, enc: Encoded, points: torch.Tensor, child_desc: torch.Tensor) -> torch.Tensor:
        return self.energy(self.parent_ndf.descriptors_from(enc, points), child_desc)

    def run(self, enc: Encoded, child_points: torch.Tensor, child_desc: torch.Tensor,
            steps: int | None = None, create_graph: bool = False, gain_scale: float = 1.0,
            dof: str | None = None, max_step_translation: float | None = None,
            max_step_rotation: float | None = None):
        """Refine from the given child points (B, M, 3) on the encoded parents.

        `dof`: "rigid" moves and turns the child; "rotation" only turns it about its centroid,
        "translation" only moves it (the other part of every step is zero); None: the dof the
        energy was trained with (`EBMConfig.dof`). `max_step_*` bound each step at test time
        in place of the trained bounds (a trust region: the steps saturate the tanh once the
        energy's gradient is large, so the bound, not the gain, sets how far a step goes).

        Returns (t (B, 3), r (B, 3), energies (steps + 1, B), points after every step
        [(B, M, 3)] * (steps + 1)); with create_graph the result is differentiable with respect
        to the energy's parameters (training)."""
        c = self.cfg
        steps = c.steps if steps is None else steps
        dof = c.dof if dof is None else dof
        if dof not in DOFS:
            from rndf.errors import RndfError

            raise RndfError(f"refinement dof must be one of {', '.join(DOFS)}, not '{dof}'")
        move_t, move_r = float(dof != "rotation"), float(dof != "translation")
        s_t = c.max_step_translation if max_step_translation is None else float(max_step_translation)
        s_r = c.max_step_rotation if max_step_rotation is None else float(max_step_rotation)
        B = child_points.shape[0]
        pivot = child_points.mean(dim=1, keepdim=True).detach()
        t = torch.zeros(B, 3, dtype=child_points.dtype, device=child_points.device, requires_grad=True)
        r = torch.zeros(B, 3, dtype=child_points.dtype, device=child_points.device, requires_grad=True)
        energies, trail = [], []
        for k in range(steps + 1):
            pts = move(child_points, pivot, t, r)
            e = self.energy_of(enc, pts, child_desc)
            energies.append(e.detach())
            trail.append(pts)
            if k == steps:
                break
            gt, gr = torch.autograd.grad(e.sum(), (t, r), create_graph=create_graph)
            a_t, a_r = (gain_scale * self.energy.log_gain.exp()).unbind()
            t = t - move_t * s_t * torch.tanh(a_t * gt / s_t)
            r = r - move_r * s_r * torch.tanh(a_r * gr / s_r)
            if not create_graph:
                t, r = t.detach().requires_grad_(True), r.detach().requires_grad_(True)
        return t.detach() if not create_graph else t, r.detach() if not create_graph else r, \
            torch.stack(energies), trail, pivot
