"""Which torch device a stage computes on: `auto` (a CUDA GPU when there is one, else the CPU),
`cpu`, `cuda` or `cuda:N`."""

from __future__ import annotations

import torch

from rndf.errors import RndfError


def resolve_device(spec: str, setting: str = "device") -> torch.device:
    """The torch device `spec` names; `setting` (e.g. `eval.device`) names the config key in errors."""
    spec = str(spec).strip().lower()
    if spec == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        device = torch.device(spec)
    except RuntimeError:
        raise RndfError(f"{setting}={spec}: not a device; use auto, cpu, cuda or cuda:N") from None
    if device.type not in ("cpu", "cuda"):
        raise RndfError(f"{setting}={spec}: only cpu and cuda devices are supported; use auto, cpu, cuda or cuda:N")
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise RndfError(f"{setting}={spec}: this machine has no CUDA device (torch.cuda.is_available() "
                            f"is False); use {setting}=auto or cpu")
        if device.index is not None and device.index >= torch.cuda.device_count():
            raise RndfError(f"{setting}={spec}: there are {torch.cuda.device_count()} CUDA devices")
    return device


def lightning_device(spec: str, setting: str = "device") -> tuple[str, list[int] | int]:
    """(accelerator, devices) for a Lightning Trainer on the device `spec` names. On a GPU the
    trainers stay deterministic (Lightning's `deterministic=True`), which cuBLAS allows only with
    a fixed workspace: CUBLAS_WORKSPACE_CONFIG is set here unless it is already."""
    import os

    device = resolve_device(spec, setting)
    if device.type == "cpu":
        return "cpu", 1
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    return "gpu", [device.index or 0]
