"""Frame localisation (spec A2): find the pose of a query set whose descriptors match a target.

    T* = argmin_T | F(T X | P) - Z |_1

over several random initialisations in parallel, Adam on axis-angle + translation; the point
cloud is encoded once. The init with the lowest final loss wins.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from rndf.errors import RndfError
from rndf.inference.objective import DescriptorMatch, SurfaceDistanceMatch
from rndf.inference.so3 import so3_exp
from rndf.models.ndf import NDF, check_cloud


@dataclass
class MatchTerm:
    """One more descriptor-matching term for `localize_frame`: the same posed query set must also
    have descriptors `target` (M, D) under `ndf` given the cloud `points` (N, 3), weighted."""

    ndf: NDF
    points: np.ndarray
    target: np.ndarray
    weight: float = 1.0


@dataclass
class SurfaceTerm:
    """A distance term for `localize_frame`: the posed query points should lie at `target` (M,)
    metres from the nearest point of `points` (N, 3), as the demo's did from the demo cloud
    (`objective.SurfaceDistanceMatch`), weighted."""

    points: np.ndarray
    target: np.ndarray
    weight: float = 1.0
    clip: float = 0.1


@dataclass
class LocalizationResult:
    pose: np.ndarray               # 4x4: the query set's frame in the cloud's world frame
    loss: float
    init_losses: np.ndarray        # final loss of every init
    init_poses: np.ndarray         # (n_inits, 4, 4)
    best_init: int
    loss_curve: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))  # (iters, n_inits)
    seconds: float = 0.0           # wall time of the localisation (encoding included)
    init_scores: np.ndarray | None = None   # the final losses plus a prior, where one picked the result

    @property
    def scores(self) -> np.ndarray:
        """What ranks the inits: `init_scores` where a prior picked the result, else the final losses."""
        return np.asarray(self.init_losses if self.init_scores is None else self.init_scores, float)


def _as_tensor(x, name: str, dtype: torch.dtype, device: torch.device | str = "cpu") -> torch.Tensor:
    t = torch.as_tensor(np.asarray(x), dtype=dtype, device=device)
    if t.ndim != 2:
        raise RndfError(f"{name}: expected a 2-D array, got shape {tuple(t.shape)}")
    return t


@contextlib.contextmanager
def _frozen(module: torch.nn.Module):
    flags = [p.requires_grad for p in module.parameters()]
    try:
        for p in module.parameters():
            p.requires_grad_(False)
        yield
    finally:
        for p, flag in zip(module.parameters(), flags):
            p.requires_grad_(flag)


def localize_frame(ndf: NDF, points, query, target, n_inits: int = 10, n_iters: int = 300,
                   seed: int = 0, lr: float = 1e-2, translation_range: float = 0.1,
                   init_rotations: np.ndarray | None = None,
                   init_translations: np.ndarray | None = None,
                   callback: Callable[[int, torch.Tensor, torch.Tensor], None] | None = None,
                   also: Sequence[MatchTerm | SurfaceTerm] = (), max_offset: float | None = None,
                   prune_after: int | Sequence[int] | None = None,
                   prune_keep: int | Sequence[int] | None = None,
                   lr_final: float | None = None, frame_inits: np.ndarray | None = None) -> LocalizationResult:
    """Localise the canonical (zero-mean) `query` (M, 3) on the cloud `points` (N, 3).

    `target` (M, D) are the descriptors the posed query set should have. `init_rotations`
    (k, 3, 3) and `init_translations` (k, 3) replace the first k random initial poses (see
    `procrustes_init`). `callback(iteration, query_points
    (n_inits, M, 3), losses (n_inits,))` sees every iteration, for recording. `also` adds
    matching terms on other clouds in the same world frame (aligning demonstrations on both
    objects at once) and `SurfaceTerm`s (distances to a cloud, usually `points` itself); the
    loss is then the weighted sum, and random inits still centre on `points`.
    `max_offset` (metres) keeps the query set's origin within that distance of the cloud's
    centroid (each Adam step is projected back onto the ball): far from every surface the
    descriptors flatten out, and a query set that drifts there can reach a lower loss than
    anywhere on the object.
    `prune_after` / `prune_keep`: after that many iterations only the `prune_keep` inits of
    lowest loss go on (the rest keep the pose and loss they had then; a callback sees them
    frozen). Adam works per coordinate, so a kept init follows the trajectory it would have
    followed unpruned, up to the float rounding of a smaller batch (which 150 iterations can
    amplify); the result changes when a dropped
    init would have won. Lists of equal length prune in stages (successive halving): after
    `prune_after[i]` iterations the best `prune_keep[i]` go on.
    `lr_final`: the step size falls from `lr` to `lr_final` along a half cosine over the
    iterations (torch's LambdaLR; None: `lr` throughout): large early steps turn a far init
    round in few iterations, small late ones settle it.
    `frame_inits` (k, 4, 4): poses of the (zero-mean) query set in the object frame the NDF's
    frame head predicts (`predicted_frame`), e.g. where the demonstrations had it; the first k
    initial poses are those poses on this cloud's predicted frame (after any
    `init_rotations`/`init_translations`, which they replace).
    """
    import time

    t_start = time.perf_counter()
    prune_at = prune_schedule(prune_after, prune_keep)
    dtype, device = next(ndf.parameters()).dtype, next(ndf.parameters()).device   # the NDF's device: CPU or a GPU
    q = _as_tensor(query, "query set", dtype, device)
    pts, objective = _match_term(MatchTerm(ndf, points, target), q, dtype)
    terms = [(1.0, objective)] + [(float(m.weight), _term(m, q, dtype)) for m in also]
    q = q - q.mean(0)
    rng = np.random.default_rng(seed)
    rots = Rotation.random(n_inits, random_state=rng).as_matrix()
    if init_rotations is not None:
        k = min(len(init_rotations), n_inits)
        rots[:k] = np.asarray(init_rotations)[:k]
    centroid = pts[0].mean(0).detach().cpu().numpy()
    trans = centroid + rng.uniform(-translation_range, translation_range, size=(n_inits, 3))
    if init_translations is not None:
        k = min(len(init_translations), n_inits)
        trans[:k] = np.asarray(init_translations)[:k]
    if frame_inits is not None and len(frame_inits):
        k = min(len(frame_inits), n_inits)
        posed = predicted_frame(ndf, objective.encoded) @ np.asarray(frame_inits, float)[:k]
        rots[:k], trans[:k] = posed[:, :3, :3], posed[:, :3, 3]
    w = torch.tensor(Rotation.from_matrix(rots).as_rotvec(), dtype=dtype, device=device, requires_grad=True)
    t = torch.tensor(trans, dtype=dtype, device=device, requires_grad=True)
    c = torch.as_tensor(centroid, dtype=dtype, device=device)

    def leash() -> None:
        if max_offset is not None:
            with torch.no_grad():
                d = t - c
                t.copy_(c + d * (max_offset / d.norm(dim=-1, keepdim=True).clamp_min(max_offset)))
    leash()
    opt = torch.optim.Adam([w, t], lr=lr)

    def lr_factor(it: int) -> float:
        if lr_final is None:
            return 1.0
        f = lr_final / lr
        return f + (1.0 - f) * 0.5 * (1.0 + np.cos(np.pi * min(it, n_iters) / max(n_iters, 1)))
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lr_factor)
    curve = []
    alive = np.arange(n_inits)                                   # inits still optimised
    final = np.full(n_inits, np.nan)
    held_w, held_t = w.detach().clone(), t.detach().clone()      # every init's latest pose
    held_X = None
    with contextlib.ExitStack() as stack:   # gradients to the poses only, never to the weights
        for model in {id(n): n for n in (ndf, *(m.ndf for m in also if isinstance(m, MatchTerm)))}.values():
            stack.enter_context(_frozen(model))
        for it in range(n_iters + 1):
            X = q @ so3_exp(w).transpose(1, 2) + t[:, None, :]
            # each term = (ndf.descriptors_from(enc, X) - target).abs().mean(dim=(1, 2))
            losses = sum(weight * term(X) for weight, term in terms)
            final[alive] = losses.detach().cpu().numpy()
            held_w[alive], held_t[alive] = w.detach(), t.detach()
            curve.append(final.copy())
            if callback is not None:
                if held_X is None:
                    held_X = X.detach().clone()
                held_X[alive] = X.detach()
                callback(it, held_X.to("cpu", copy=True), torch.as_tensor(final.copy()))
            if it == n_iters:
                break
            opt.zero_grad()
            losses.sum().backward()
            opt.step()
            sched.step()
            if it in prune_at and prune_at[it] < len(alive):
                keep = np.sort(np.argsort(final[alive], kind="stable")[:prune_at[it]])
                w, t, opt = _keep_inits(opt, w, t, keep, lr)
                sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda k, done=it + 1: lr_factor(done + k))
                alive = alive[keep]
            leash()
    best = int(np.argmin(final))
    poses = np.tile(np.eye(4), (n_inits, 1, 1))
    poses[:, :3, :3] = so3_exp(held_w).double().cpu().numpy()
    poses[:, :3, 3] = held_t.double().cpu().numpy()
    return LocalizationResult(poses[best], float(final[best]), final, poses, best, np.stack(curve),
                              time.perf_counter() - t_start)


def prune_schedule(prune_after: int | Sequence[int] | None,
                   prune_keep: int | Sequence[int] | None) -> dict[int, int]:
    """{iteration: inits kept after it} from `localize_frame`'s prune_after / prune_keep (both
    scalars or both lists of one length; None in either: no pruning)."""
    if prune_after is None or prune_keep is None:
        return {}
    after = [prune_after] if np.isscalar(prune_after) else list(prune_after)
    keep = [prune_keep] if np.isscalar(prune_keep) else list(prune_keep)
    if len(after) != len(keep):
        raise RndfError(f"localize: prune_after {after} and prune_keep {keep} must have one length "
                        "(one kept count per pruning iteration)")
    if any(int(a) < 0 for a in after) or len(set(int(a) for a in after)) != len(after):
        raise RndfError(f"localize: prune_after {after} must be distinct iterations >= 0")
    if any(int(k) < 1 for k in keep):
        raise RndfError(f"localize: prune_keep {keep} must keep at least one init at each pruning")
    return {int(a): int(k) for a, k in zip(after, keep)}


def _keep_inits(opt: torch.optim.Adam, w: torch.Tensor, t: torch.Tensor, keep: np.ndarray, lr: float):
    """The rows `keep` of the pose parameters, with their Adam moments: a new optimiser that
    continues exactly as the old one would have for those rows."""
    idx = torch.as_tensor(keep, device=w.device)
    new = [p.detach()[idx].clone().requires_grad_(True) for p in (w, t)]
    opt2 = torch.optim.Adam(new, lr=lr)
    for old, p in zip((w, t), new):
        opt2.state[p] = {k: (v[idx].clone() if torch.is_tensor(v) and v.ndim > 0 else v)
                         for k, v in opt.state[old].items()}
    return new[0], new[1], opt2


def _term(m: MatchTerm | SurfaceTerm, query: torch.Tensor, dtype: torch.dtype):
    if isinstance(m, MatchTerm):
        return _match_term(m, query, dtype)[1]
    pts = _as_tensor(m.points, "point cloud", dtype, query.device)
    check_cloud(pts[None], "surface term: point cloud", min_points=1)
    tgt = torch.as_tensor(np.asarray(m.target), dtype=dtype, device=query.device).reshape(-1)
    if tgt.shape != (query.shape[0],):
        raise RndfError(f"surface term: {tgt.shape[0]} target distances for {query.shape[0]} query points")
    return SurfaceDistanceMatch(pts[None], tgt, m.clip)


def _match_term(m: MatchTerm, query: torch.Tensor, dtype: torch.dtype):
    """(the cloud tensor (1, N, 3), its fused objective) for one matching term, checked."""
    device = next(m.ndf.parameters()).device
    pts = _as_tensor(m.points, "point cloud", dtype, device)[None]
    check_cloud(pts)
    tgt = _as_tensor(m.target, "target descriptors", dtype, device)
    if tgt.shape != (query.shape[0], m.ndf.descriptor_dim):
        raise RndfError(f"target descriptors have shape {tuple(tgt.shape)}; expected "
                        f"({query.shape[0]}, {m.ndf.descriptor_dim}) for the {m.ndf.category} NDF and "
                        "this query set (were they built with another checkpoint?)")
    with torch.no_grad():
        enc = m.ndf.encode(pts.to(next(m.ndf.parameters()).dtype))
    return pts, DescriptorMatch(m.ndf, enc, tgt)


def predicted_frame(ndf: NDF, enc) -> np.ndarray:
    """4x4 world pose of the object frame the NDF's frame head predicts on an encoded cloud
    (`NDF.object_frame`: up axis, heading axis, centre offset): z the up axis, x the heading made
    orthogonal to it, origin the predicted centre. Equivariant like the latent, so a pose given
    in this frame on one instance transfers to another in any pose."""
    if ndf.frame_head is None:
        raise RndfError(f"frame inits need an NDF with a frame head; the {ndf.category} NDF has none "
                        "(model.frame_head=false): localise from random inits (eval/localize=random)")
    with torch.no_grad():
        f = ndf.object_frame(enc)[0].double().cpu().numpy()       # (3, 3): up, heading, centre offset
    up = f[:, 0] / max(np.linalg.norm(f[:, 0]), 1e-12)
    heading = f[:, 1] - (f[:, 1] @ up) * up
    if np.linalg.norm(heading) < 1e-9:                            # no heading (never in practice): any orthogonal
        heading = np.cross(up, np.eye(3)[np.argmin(np.abs(up))])
    heading /= np.linalg.norm(heading)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([heading, np.cross(up, heading), up], axis=1)
    pose[:3, 3] = enc.centre[0, 0].double().cpu().numpy() + float(enc.unit.flatten()[0]) * f[:, 2]
    return pose


def procrustes_init(ndf: NDF, reference_points, reference_frame: np.ndarray, points,
                    n: int = 4, spread_deg: float = 20.0, seed: int = 0
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Initial poses for `localize_frame` from the equivariant latents, without optimisation.

    The encoder's latent rotates with the cloud (Z' = R Z), so an orthogonal Procrustes fit of
    the observed cloud's latent to the reference cloud's gives a rotation estimate even across
    instances. `reference_frame` (4x4) is the query set's pose on the reference cloud; the
    estimate maps it onto `points`, and n - 1 more inits are perturbed by up to `spread_deg`.
    Returns (rotations (n, 3, 3), translations (n, 3)).
    """
    dtype, device = next(ndf.parameters()).dtype, next(ndf.parameters()).device
    with torch.no_grad():
        ref = ndf.encode(torch.as_tensor(np.asarray(reference_points), dtype=dtype, device=device)[None])
        obs = ndf.encode(torch.as_tensor(np.asarray(points), dtype=dtype, device=device)[None])
    za, zb = ref.latent[0].double().cpu().numpy(), obs.latent[0].double().cpu().numpy()
    u, _, vt = np.linalg.svd(zb @ za.T)
    d = np.sign(np.linalg.det(u @ vt))
    R = u @ np.diag([1.0, 1.0, d]) @ vt
    ca, cb = ref.centre[0, 0].double().cpu().numpy(), obs.centre[0, 0].double().cpu().numpy()
    ua, ub = float(ref.unit.flatten()[0]), float(obs.unit.flatten()[0])
    rot = R @ reference_frame[:3, :3]
    trans = cb + (ub / ua) * (R @ (reference_frame[:3, 3] - ca))
    rng = np.random.default_rng(seed)
    rots = [rot]
    for _ in range(n - 1):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = np.deg2rad(rng.uniform(0, spread_deg))
        rots.append(Rotation.from_rotvec(axis * angle).as_matrix() @ rot)
    return np.stack(rots), np.repeat(trans[None], n, axis=0)
