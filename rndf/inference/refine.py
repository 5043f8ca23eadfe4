"""Test-time refinement of a predicted T_B by descent on a task's relation energy."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from rndf.errors import RndfError
from rndf.geometry import transform_points
from rndf.inference.localize import _frozen
from rndf.models.ebm import Refiner, RelationEnergy, motion_matrix
from rndf.models.ndf import NDF, check_cloud
from rndf.settings import RefineSettings


@dataclass
class RefineResult:
    T_B: np.ndarray                       # refined 4x4 world transform of the child
    correction: np.ndarray                # the rigid motion applied after the prediction (4x4)
    energies: list = field(default_factory=list)   # energy before and after every step
    shift_m: float = 0.0                  # how far the child's centroid moved
    rotation_deg: float = 0.0             # how far the child turned (about its centroid)


def refine_relation(energy: RelationEnergy, parent_ndf: NDF, child_ndf: NDF, parent_points, child_points,
                    T_B: np.ndarray, settings: RefineSettings | None = None, seed: int = 0) -> RefineResult:
    """Move the child, already placed by T_B, by gradient descent on the energy; returns T_B'."""
    s = settings or RefineSettings()
    rng = np.random.default_rng(seed)
    dtype = next(parent_ndf.parameters()).dtype
    parent = np.asarray(parent_points, float)
    child = transform_points(np.asarray(T_B, float), np.asarray(child_points, float))
    for name, pts in (("parent", parent), ("child", child)):
        check_cloud(torch.as_tensor(pts)[None], f"{name} point cloud")
    parent = parent[rng.choice(len(parent), s.n_parent_points, replace=len(parent) < s.n_parent_points)]
    m = energy.cfg.n_points
    child = child[rng.choice(len(child), m, replace=len(child) < m)]
    refiner = Refiner(energy, parent_ndf)
    P = torch.as_tensor(parent, dtype=dtype)[None]
    C = torch.as_tensor(child, dtype=dtype)[None]
    with torch.no_grad():
        enc = parent_ndf.encode(P)
        child_desc = child_ndf.descriptors(C, C)
    with _frozen(energy), _frozen(parent_ndf):     # gradients to the motion only
        t, r, energies, _, pivot = refiner.run(enc, C, child_desc, steps=s.steps, gain_scale=s.gain_scale,
                                                    dof=s.dof, max_step_translation=s.max_step_translation,
                                                    max_step_rotation=s.max_step_rotation)
    D = motion_matrix(pivot.double(), t.double(), r.double())[0].numpy()
    if not np.isfinite(D).all():
        raise RndfError("energy refinement diverged (non-finite pose); check the energy checkpoint")
    angle = float(np.degrees(np.arccos(np.clip((np.trace(D[:3, :3]) - 1) / 2, -1.0, 1.0))))
    return RefineResult(D @ np.asarray(T_B, float), D, [float(e) for e in energies[:, 0]],
                        float(np.linalg.norm(t.double().numpy())), angle)


class EnergyRefiner:
    """A task's relation energy loaded for refinement, checked against the two NDFs."""

    def __init__(self, path: str | Path, task: str, parent_ndf: NDF, child_ndf: NDF,
                 settings: RefineSettings | None = None):
        from rndf.models.ebm_train import check_energy_fits, load_ebm

        self.energy, self.meta = load_ebm(path, task=task)
        check_energy_fits(self.meta, parent_ndf, child_ndf, str(path))
        self.parent_ndf, self.child_ndf = parent_ndf, child_ndf
        self.settings = settings or RefineSettings()

    def __call__(self, parent_points, child_points, T_B, seed: int = 0) -> RefineResult:
        return refine_relation(self.energy, self.parent_ndf, self.child_ndf, parent_points, child_points,
                               T_B, self.settings, seed)
