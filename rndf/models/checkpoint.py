"""Release checkpoints: weights plus everything needed to rebuild and audit them.

A release file is a `torch.save` of plain containers and tensors, loaded with
`weights_only=True`, so opening a checkpoint never runs code.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path

import torch

from rndf.errors import RndfError
from rndf.io import atomic_path, sha256_file
from rndf.models.ndf import NDF, NDFConfig

FORMAT = "rndf-ndf/1"


def save_ndf(path: str | Path, ndf: NDF, config: dict, data_manifest_sha256: str,
             provenance: dict, metrics: dict | None = None) -> None:
    payload = {
        "format": FORMAT,
        "category": ndf.category,
        "model_config": ndf.cfg.to_dict(),
        "state_dict": {k: v.detach().to(torch.float32).cpu().clone() for k, v in ndf.state_dict().items()},
        "config": config,
        "data_manifest_sha256": data_manifest_sha256,
        "provenance": provenance,
        "metrics": metrics or {},
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def read_payload(path: str | Path, fmt: str, what: str, how_to_make: str, kind: str | None = None) -> dict:
    """A `torch.save`d dict of plain containers and tensors, loaded with `weights_only=True`."""
    path = Path(path)
    if not path.is_file():
        raise RndfError(f"{what} {path} does not exist; {how_to_make} or check the path")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except (RuntimeError, pickle.UnpicklingError, zipfile.BadZipFile, EOFError, ValueError) as exc:
        raise RndfError(f"{what} {path} is corrupt or not an rndf {what} "
                        f"({type(exc).__name__}); {how_to_make} again") from None
    if not isinstance(payload, dict) or payload.get("format") != fmt:
        raise RndfError(f"{path} is not an rndf {kind or what} (format {fmt} expected)")
    return payload


def save_payload(path: str | Path, payload: dict) -> None:
    """`torch.save` of plain containers and tensors, atomically (a temporary file renamed)."""
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)


def read_task_payload(path: str | Path, fmt: str, what: str, how_to_make: str, task: str | None = None) -> dict:
    """`read_payload` of a per-task file (targets, demo patches), refused when built for another task."""
    p = read_payload(path, fmt, what, how_to_make)
    if task is not None and p["task"] != task:
        raise RndfError(f"{what} {path} were built for task '{p['task']}', not '{task}'")
    return p


def read_checkpoint(path: str | Path) -> dict:
    return read_payload(path, FORMAT, "checkpoint", "train it (python -m pipelines.train_ndf)",
                        kind="NDF checkpoint")


def load_ndf(path: str | Path, category: str | None = None, dtype: torch.dtype = torch.float32,
             device: torch.device | str = "cpu") -> NDF:
    """An eval-mode NDF from a release checkpoint on `device`; `category` guards against the wrong file."""
    payload = read_checkpoint(path)
    if category is not None and payload["category"] != category:
        raise RndfError(f"checkpoint {path} is an NDF for '{payload['category']}', not '{category}'")
    ndf = NDF(NDFConfig.from_dict(payload["model_config"]), payload["category"])
    try:
        ndf.load_state_dict(payload["state_dict"])
    except RuntimeError as exc:
        raise RndfError(f"checkpoint {path}: weights do not fit its model config ({exc})") from None
    ndf.metadata = {k: payload[k] for k in ("config", "data_manifest_sha256", "provenance", "metrics")}
    # what the targets and energies built with this file recorded (RelationTargets.check_models)
    ndf.metadata.update(checkpoint_sha256=sha256_file(path), checkpoint_path=str(path))
    return ndf.to(device=device, dtype=dtype).eval()


def fine_tuning_start(metadata: dict, root: str | Path | None = None, _index: dict | None = None) -> Path | None:
    """The file a fine-tuned checkpoint (`metadata`: its payload or `ndf.metadata`) started from:
    its recorded `init_from` when that file still has the recorded sha256, else a checkpoint
    under `root`/models/ with that sha256 (the start moved, e.g. a release promoted over it kept
    its start as a candidate file); None when it has no start or the start is gone. `_index`: a
    dict to cache the models/ hashes in across calls."""
    sha = metadata.get("metrics", {}).get("init_from_sha256")
    start = metadata.get("config", {}).get("init_from")
    if not (sha and start):
        return None
    root = Path(root) if root is not None else Path.cwd()
    path = Path(start) if Path(start).is_absolute() else root / start
    if path.is_file() and sha256_file(path) == sha:
        return path
    index = _index if _index is not None else {}
    if not index:
        index.update({sha256_file(f): f for f in sorted((root / "models").rglob("*.ckpt"))})
    return index.get(sha)


def training_totals(metadata: dict, _depth: int = 0) -> tuple[int, float]:
    """(steps, training minutes) of a checkpoint counted from scratch: a fine-tuned one
    (`init_from`) adds its start's totals, read from the start file when its sha256 still matches
    (else from the `init_from_steps` / `init_from_train_minutes` it recorded, if any)."""
    m = metadata.get("metrics", {})
    steps, minutes = int(m.get("step", m.get("steps", -1))), float(m.get("train_minutes", float("nan")))
    sha = m.get("init_from_sha256")
    if not sha:
        return steps, minutes
    start = fine_tuning_start(metadata)
    if _depth < 16 and start is not None:
        p = read_checkpoint(start)
        s0, m0 = training_totals(p, _depth + 1)
    elif "init_from_steps" in m:
        s0, m0 = int(m["init_from_steps"]), float(m.get("init_from_train_minutes", float("nan")))
    else:
        raise RndfError(f"fine-tuned from {metadata.get('config', {}).get('init_from')}, which is missing or "
                        "changed: its steps are unknown")
    return steps + s0, minutes + m0
