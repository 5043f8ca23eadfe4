"""Clearance of a placement: push the placed child out of the parent by the smallest translation.

A relative pose T_B that is right to about a centimetre can still sink the child into the parent
by several millimetres (a handle through the peg, a bottle through the container's floor), and
released there the child is stuck or shot away. The observed depth views tell the free space
from the objects' insides (`DepthViews.inside`: a point some camera saw through is free); with
each cloud's nearest-point distance this gives a signed distance to each object. The child's
points, moved by T_B, are tested against the parent, and the parent's points against the child
(mapped back into the child's observed pose), for candidate translations of growing length in
`n_directions` directions; the shortest one that leaves every tested point at least `clearance`
outside the other object is applied (the child then falls the last millimetres when released).
Views of an unsegmented scene also name the clusters that are neither object `obstacle`
(distractors): with `obstacles` the child is cleared from those as from the parent (supp. A7's
collision cost), its points tested against them (one way: the child's inside, told from its own
views, would take in a mug's cavity and refuse every push).
A direction is first tried on the few points that stopped it at the last length (`witnesses`):
nearly all fail there, and only the others are tested on every point, which gives the same push
as testing every point everywhere for ~1/7 of the time (benchmarks/clearance_speed.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rndf.errors import RndfError
from rndf.geometry import fibonacci_sphere, transform_points
from rndf.settings import ClearanceSettings


@dataclass
class ClearanceResult:
    T_B: np.ndarray                # the pushed relative pose
    push: np.ndarray               # (3,) world translation applied after T_B
    overlap_m: float               # the deepest violation before the push (clearance - signed distance)
    residual_m: float              # after it: 0 when cleared, else the overlap (the pose is left as it was)
    cleared: bool


class _SignedDistance:
    """Signed distance to an observed object: the nearest-point distance to its cloud, negative
    where the views say the point may be inside it."""

    def __init__(self, cloud: np.ndarray, views, role: str, max_behind: float):
        from scipy.spatial import cKDTree

        self.tree, self.views, self.role, self.max_behind = cKDTree(cloud), views, role, max_behind

    def __call__(self, points: np.ndarray, bound: float = np.inf) -> np.ndarray:
        """Signed distances; with `bound`, those beyond it are +-inf (the k-d tree stops looking
        there, which is most of the cost: a search that only asks whether a point is within the
        clearance gets the same answer)."""
        d = self.tree.query(points, distance_upper_bound=bound)[0]
        return np.where(self.views.inside(points, self.role, self.max_behind), -d, d)


def _near(points: np.ndarray, other: np.ndarray, reach: float, n: int, rng: np.random.Generator) -> np.ndarray:
    from scipy.spatial import cKDTree

    close = points[cKDTree(other).query(points, distance_upper_bound=reach)[0] < np.inf]
    return close if len(close) <= n else close[rng.choice(len(close), n, replace=False)]


def _check_cloud(name: str, points) -> np.ndarray:
    points = np.asarray(points, np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise RndfError(f"clearance: the {name} cloud must be a non-empty (N, 3) array, got shape {points.shape}")
    if not np.isfinite(points).all():
        raise RndfError(f"clearance: the {name} cloud has NaN or infinite points; drop them before placing")
    return points


def resolve_overlap(T_B, parent_points, child_points, views, settings: ClearanceSettings | None = None
                    ) -> ClearanceResult:
    """The shortest translation (to `settings.step`) after T_B that clears the child from the parent
    and, with `settings.obstacles` and views that name an `obstacle` (the other objects of an
    unsegmented scene), from those too.

    `views` (`rndf.sim.DepthViews`) must label the objects `parent` and `child`, both as observed
    when `parent_points` and `child_points` (world) were taken. When no tried translation clears
    every point, T_B is returned unchanged (`cleared` False): a push that long means the overlap
    estimate is wrong (an unobserved cavity taken for the inside) more often than the placement."""
    s = settings or ClearanceSettings()
    T_B = np.asarray(T_B, np.float64)
    if T_B.shape != (4, 4) or not np.isfinite(T_B).all():
        raise RndfError(f"clearance: T_B must be a finite 4x4 pose, got shape {T_B.shape}"
                        + ("" if T_B.shape != (4, 4) else " with NaN or infinite entries"))
    parent_points, child_points = _check_cloud("parent", parent_points), _check_cloud("child", child_points)
    for role in ("parent", "child"):
        if role not in views.roles:
            raise RndfError(f"clearance: the depth views have no '{role}' object (they label {sorted(views.roles)})")
    rng = np.random.default_rng(s.seed)
    placed = transform_points(T_B, child_points)
    reach = s.max_push + s.clearance + 0.005
    # what the child must keep clear of: the parent and, where the views name them, the other objects
    fixed = [(parent_points, _SignedDistance(parent_points, views, "parent", s.max_behind))]
    if s.obstacles and "obstacle" in views.roles:
        others = views.points_of("obstacle")
        if len(others):
            fixed.append((others, _SignedDistance(others, views, "obstacle", s.obstacle_max_behind)))
    fixed_points = np.concatenate([f[0] for f in fixed])
    child_test = _near(placed, fixed_points, reach, s.n_points, rng)
    # the parent's points against the child too (a peg between the child's observed points); the
    # obstacles' are not: the child's inside, seen from its own views, would hold a mug's cavity
    parent_test = _near(parent_points, placed, reach, s.n_points, rng) if s.two_way else parent_points[:0]

    def to_parent(points: np.ndarray, bound: float = np.inf) -> np.ndarray:
        d = fixed[0][1](points, bound)
        for _, other in fixed[1:]:
            d = np.minimum(d, other(points, bound))
        return d

    to_child = _SignedDistance(child_points, views, "child", s.max_behind)
    R_inv, p = T_B[:3, :3].T, T_B[:3, 3]

    tested = len(child_test) + len(parent_test)

    def margins(ts: np.ndarray, idx: np.ndarray, bound: float = 2 * s.clearance) -> np.ndarray:
        """(K,) how far tested point idx[k], with the child moved by ts[k], is inside the other object
        (clearance - signed distance; <= 0 where clear). idx counts the child's points, then the parent's.
        Distances beyond `bound` (> clearance) are not measured: those margins are +-inf, of the right
        sign, so which translations clear is exact (`bound=inf` measures every one)."""
        out = np.empty(len(idx))
        on_child = idx < len(child_test)
        if on_child.any():
            out[on_child] = s.clearance - to_parent(child_test[idx[on_child]] + ts[on_child], bound)
        if (~on_child).any():
            # a parent point y is inside the moved child where R^T (y - t - p) is inside the observed one
            y = parent_test[idx[~on_child] - len(child_test)]
            out[~on_child] = s.clearance - to_child((y - ts[~on_child] - p) @ R_inv.T, bound)
        return out

    k = min(s.witnesses, tested)

    def clear(ts: np.ndarray, witnesses: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        """(C,) whether candidate translation ts[c] leaves every tested point clear, and the (C, k)
        witnesses for the next length. Direction c is first tried on the k points that stopped it at
        the last length (`witnesses[c]`; every direction has them after the first length, since any
        clear one ends the search): most fail there, and only the rest are tested on every point, so
        the answer is the full test's."""
        ok = np.ones(len(ts), bool)
        if witnesses is not None:
            on_witnesses = margins(np.repeat(ts, k, axis=0), witnesses.ravel()).reshape(len(ts), k)
            ok = ~np.any(on_witnesses > 0, axis=1)
        full = np.flatnonzero(ok)
        if len(full):
            m = margins(np.repeat(ts[full], tested, axis=0), np.tile(np.arange(tested), len(full)))
            m = m.reshape(len(full), tested)
            failed = m.max(axis=1) > 0
            ok[full[failed]] = False
            if k:
                witnesses = np.zeros((len(ts), k), int) if witnesses is None else witnesses
                witnesses[full[failed]] = np.argpartition(-m[failed], k - 1, axis=1)[:, :k]
        return ok, witnesses

    overlap = float(max(0.0, margins(np.zeros((tested, 3)), np.arange(tested), np.inf).max())) if tested else 0.0
    push = np.zeros(3)
    if overlap > 0:
        directions = fibonacci_sphere(s.n_directions)
        witnesses = None
        for length in np.arange(1, int(round(s.max_push / s.step)) + 1) * s.step:
            ok, witnesses = clear(length * directions, witnesses)
            if ok.any():
                push = length * directions[int(np.flatnonzero(ok)[0])]
                break
    cleared = overlap == 0.0 or bool(np.any(push))
    out = T_B.copy()
    out[:3, 3] += push
    return ClearanceResult(out, push, overlap, 0.0 if cleared else overlap, cleared)
