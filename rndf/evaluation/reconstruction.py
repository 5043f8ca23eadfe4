"""Reconstruction quality of an NDF on held-out instances seen as rendered clouds."""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import torch

from rndf.geometry import make_pose, transform_points, yaw_rotation
from rndf.objects.instance import ObjectInstance
from rndf.objects.meshio import load_mesh
from rndf.sdf import signed_distance
from rndf.sim import Scene, cameras_from_config


def reconstruction_metrics(ndf, instances: Sequence[ObjectInstance], scene_cfg: Mapping,
                           n_points: int = 1000, n_eval: int = 100_000, pad: float = 0.02,
                           seed: int = 0) -> dict:
    """Occupancy IoU on `n_eval` points uniform in the padded bounding box, and the mean
    |SDF error| of points within 1 cm of the surface, averaged over instances."""
    rng = np.random.default_rng(seed)
    ious, near_errs = [], []
    with Scene(scene_cfg) as scene:
        for inst in instances:
            pose = make_pose(yaw_rotation(rng.uniform(0, 2 * np.pi)), (0.5, 0.0, scene.table_top))
            body = scene.add_object(inst, pose, fixed=True)
            cloud = scene.observe(cameras_from_config(scene.cfg["cameras"]), [body])[body]
            scene.remove(body)
            cloud = cloud[rng.choice(len(cloud), n_points, replace=len(cloud) < n_points)]
            mesh = load_mesh(inst.visual_path)
            lo, hi = mesh.vertices.min(0) - pad, mesh.vertices.max(0) + pad
            local = rng.uniform(lo, hi, size=(n_eval, 3))
            truth = signed_distance(mesh.vertices, mesh.faces, local)
            with torch.no_grad():
                pred = np.concatenate([
                    ndf.sdf(torch.tensor(cloud[None], dtype=torch.float32),
                            torch.tensor(transform_points(pose, chunk)[None], dtype=torch.float32))[0].numpy()
                    for chunk in np.array_split(local, 10)])
            inside_p, inside_t = pred < 0, truth < 0
            ious.append(float((inside_p & inside_t).sum() / max((inside_p | inside_t).sum(), 1)))
            near = np.abs(truth) < 0.01
            near_errs.append(float(np.abs(pred - truth)[near].mean()))
    return {"n_instances": len(instances), "iou": float(np.mean(ious)),
            "near_surface_abs_err_m": float(np.mean(near_errs)), "iou_per_instance": ious}
