"""Which cluster of a segmented scene is the parent and which the child, without the simulator's
labels: the cluster whose cloud the role's NDF explains best.

For each role and cluster, the role's query set is localised on the cluster with the role's NDF
and target descriptors (the same localisation the relation runs); the final descriptor loss says
how well the cluster has the demonstrated part. Each role's losses are divided by its smallest,
so both roles count alike, and the assignment with the least total (scipy's
`linear_sum_assignment`) gives every role its own cluster.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rndf.errors import RndfError

ROLES = ("parent", "child")


@dataclass
class RoleAssignment:
    clusters: dict[str, int]        # role -> index of its cluster
    losses: np.ndarray              # (2, n_clusters) localisation loss of each role on each cluster

    def record(self) -> dict:
        return {"clusters": dict(self.clusters), "losses": np.round(self.losses, 6).tolist()}


def assign_roles(losses: np.ndarray) -> dict[str, int]:
    """role -> cluster from a (2, n_clusters) loss matrix (rows parent, child)."""
    from scipy.optimize import linear_sum_assignment

    losses = np.asarray(losses, np.float64)
    if losses.shape[1] < 2:
        raise RndfError(f"segmentation found {losses.shape[1]} object(s) on the table; a relation needs two")
    relative = losses / np.maximum(losses.min(1, keepdims=True), 1e-12)
    rows, cols = linear_sum_assignment(relative)
    return {ROLES[r]: int(c) for r, c in zip(rows, cols)}


def role_losses(relation, clusters: list[np.ndarray], seed: int) -> np.ndarray:
    """(2, n) final localisation loss of the parent's and the child's query set on each cluster
    (`relation`: an `rndf.inference.relation.Relation`)."""
    from rndf.inference.relation import localize

    t, s = relation.targets, relation.settings
    spec = {"parent": (relation.parent_ndf, t.target_parent, t.distance_parent, t.frame_query_parent),
            "child": (relation.child_ndf, t.target_child, t.distance_child, t.frame_query_child)}
    out = np.zeros((2, len(clusters)))
    for r, role in enumerate(ROLES):
        ndf, target, distance, frames = spec[role]
        for k, cloud in enumerate(clusters):
            res = localize(ndf, cloud, t.query, target, s, seed=seed + 2 * k + r, distance=distance,
                           frames=frames, flips=role in s.flip_roles)
            out[r, k] = res.loss
    return out


def roles_of(relation, clusters: list[np.ndarray], seed: int) -> RoleAssignment:
    losses = role_losses(relation, clusters, seed)
    return RoleAssignment(assign_roles(losses), losses)
