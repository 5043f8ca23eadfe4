"""Pose Regression, the paper's third method (R-NDF supp. A5.3, Table 4): an MLP that regresses the
child's motion T_B from the two clouds' embeddings by the pretrained NDF encoders.

The embedding of a cloud is its NDF's equivariant latent Z (3 x L, flattened) and its size (the
encoder's scale unit); the encoders stay frozen. The MLP (Dense 256, Dense 256, Dense 6) outputs a
translation t and an axis-angle a; the prediction moves the child about its centroid c_B and puts
it relative to the parent's centroid c_A:

    T_B x = R(a) (x - c_B) + c_A + t

(the paper regresses T_B's six numbers directly; centring both is what lets an MLP fit them at
all, as the clouds lie anywhere on the table). Trained, as in the paper, by the Chamfer distance
between the child moved by the prediction and by the truth, which leaves the child's own
symmetries free (`rndf.baselines.pose_regression_train`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from scipy.spatial.transform import Rotation
from torch import nn

from rndf.errors import RndfError
from rndf.inference.so3 import so3_exp
from rndf.models.checkpoint import read_payload, save_payload
from rndf.settings import PoseRegressionConfig

POSE_REGRESSION_FORMAT = "rndf-pose-regression-v1"


def embedding(ndf, points: torch.Tensor) -> torch.Tensor:
    """(B, 3L + 1): a cloud's flattened NDF latent and its scale unit (the encoder frozen)."""
    with torch.no_grad():
        enc = ndf.encode(points)
    return torch.cat([enc.latent.flatten(1), enc.unit.flatten(1)], 1)


def se3_from_output(out: torch.Tensor, child_centre: torch.Tensor, parent_centre: torch.Tensor,
                    translation_scale: float) -> tuple[torch.Tensor, torch.Tensor]:
    """(R (B, 3, 3), translation (B, 3)) of T_B x = R x + t from the MLP's output (B, 6)."""
    R = so3_exp(out[:, 3:])
    t = parent_centre + translation_scale * out[:, :3] - (R @ child_centre[..., None])[..., 0]
    return R, t


class PoseRegressor(nn.Module):
    def __init__(self, cfg: PoseRegressionConfig, parent_dim: int, child_dim: int):
        super().__init__()
        self.cfg, self.parent_dim, self.child_dim = cfg, int(parent_dim), int(child_dim)
        layers, width = [], self.parent_dim + self.child_dim
        for _ in range(cfg.n_layers):
            layers += [nn.Linear(width, cfg.hidden), nn.ReLU()]
            width = cfg.hidden
        layers.append(nn.Linear(width, 6))
        self.mlp = nn.Sequential(*layers)
        nn.init.zeros_(self.mlp[-1].weight)     # start at the identity rotation, centroids together
        nn.init.zeros_(self.mlp[-1].bias)

    def forward(self, parent_embedding: torch.Tensor, child_embedding: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat([parent_embedding, child_embedding], 1))

    def motion(self, parent_embedding, child_embedding, parent_centre, child_centre):
        """(R, t) of T_B for clouds with these embeddings and centroids (B, 3)."""
        return se3_from_output(self(parent_embedding, child_embedding), child_centre, parent_centre,
                               self.cfg.translation_scale)


def save_pose_regressor(path: str | Path, model: PoseRegressor, task: str, parent_category: str,
                        child_category: str, config: dict, inputs: dict, provenance: dict, metrics: dict) -> None:
    payload = {"format": POSE_REGRESSION_FORMAT, "task": task, "parent_category": parent_category,
               "child_category": child_category, "model_config": model.cfg.to_dict(),
               "parent_dim": model.parent_dim, "child_dim": model.child_dim,
               "state_dict": {k: v.detach().float().cpu().clone() for k, v in model.state_dict().items()},
               "config": config, "inputs": inputs, "provenance": provenance, "metrics": metrics}
    save_payload(path, payload)


def load_pose_regressor(path: str | Path, task: str | None = None) -> tuple[PoseRegressor, dict]:
    """(model in eval mode, the payload without weights); clear errors for a wrong file."""
    p = read_payload(path, POSE_REGRESSION_FORMAT, "pose regression model",
                     "train it (python -m pipelines.train_pose_regression task=<task>)")
    if task is not None and p["task"] != task:
        raise RndfError(f"pose regression model {path} was trained for task '{p['task']}', not '{task}'")
    model = PoseRegressor(PoseRegressionConfig.from_dict(p["model_config"]), p["parent_dim"], p["child_dim"])
    model.load_state_dict(p["state_dict"])
    return model.eval(), {k: v for k, v in p.items() if k != "state_dict"}


def check_encoders_fit(meta: dict, parent_ndf, child_ndf, path: str) -> None:
    """The NDFs given are the ones the model's embeddings came from (by sha256), else a clear error."""
    for role, ndf in (("parent", parent_ndf), ("child", child_ndf)):
        if ndf.category != meta[f"{role}_category"]:
            raise RndfError(f"{path} needs a {meta[f'{role}_category']} NDF as {role}, got {ndf.category}")
        source = meta["config"][f"{role}_checkpoint"]
        trained_with, loaded = meta["inputs"].get(source), ndf.metadata.get("checkpoint_sha256")
        if trained_with and loaded and trained_with != loaded:
            raise RndfError(f"{path} was trained on the embeddings of {source} (sha256 {trained_with[:12]}), not of "
                            f"{ndf.metadata.get('checkpoint_path', 'this checkpoint')} ({loaded[:12]}): retrain it "
                            f"(python -m pipelines.train_pose_regression task={meta['task']})")


def resample(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    return np.asarray(points, float)[rng.choice(len(points), n, replace=len(points) < n)]


class PoseRegressionPredictor:
    """eval.method=pose_regression: T_B from one forward pass of the regressor."""
    uses_truth, records = False, False

    def __init__(self, model: PoseRegressor, parent_ndf, child_ndf, device: torch.device):
        self.model, self.parent_ndf, self.child_ndf = model.to(device), parent_ndf.to(device), child_ndf.to(device)
        self.device = device

    def predict(self, obs, recorder=None):
        from rndf.evaluation.predictors import Prediction
        from rndf.evaluation.records import StagePoses, StepRecords

        rng = np.random.default_rng(int(obs.seed))
        n = self.model.cfg.n_points
        clouds = [torch.tensor(resample(p, n, rng), dtype=torch.float32, device=self.device)[None]
                  for p in (obs.parent_points, obs.child_points)]
        with torch.no_grad():
            R, t = self.model.motion(embedding(self.parent_ndf, clouds[0]), embedding(self.child_ndf, clouds[1]),
                                     clouds[0].mean(1), clouds[1].mean(1))
        T_B = np.eye(4)
        T_B[:3, :3], T_B[:3, 3] = R[0].double().cpu().numpy(), t[0].double().cpu().numpy()
        angle = float(np.rad2deg(Rotation.from_matrix(T_B[:3, :3]).magnitude()))
        return Prediction(T_B, StagePoses(predicted=T_B.tolist()),
                          steps=StepRecords(method={"rotation_deg": angle}))
