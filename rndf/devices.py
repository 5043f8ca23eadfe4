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


ACCELERATORS = ("auto", "cpu", "gpu")
STRATEGIES = ("auto", "ddp")
PRECISIONS = ("32-true", "bf16-mixed", "16-mixed", "64-true")


def trainer_settings(tc, setting: str = "trainer") -> dict:
    """Lightning Trainer keyword arguments from a `trainer:` config block (accelerator, devices,
    strategy, precision). `accelerator: auto` is a CUDA GPU when there is one, else the CPU;
    `devices: auto` is one device (one process: the runs stay deterministic); N devices run N
    processes (`strategy: ddp`: Lightning starts the command N - 1 more times; gloo on the CPU)."""
    import os

    accelerator, devices = str(tc["accelerator"]).lower(), tc["devices"]
    strategy, precision = str(tc["strategy"]).lower(), str(tc["precision"])
    if accelerator not in ACCELERATORS:
        raise RndfError(f"{setting}.accelerator={accelerator}: use one of {', '.join(ACCELERATORS)}")
    if strategy not in STRATEGIES:
        raise RndfError(f"{setting}.strategy={strategy}: use one of {', '.join(STRATEGIES)}")
    if precision not in PRECISIONS:
        raise RndfError(f"{setting}.precision={precision}: use one of {', '.join(PRECISIONS)}")
    if accelerator == "auto":
        accelerator = "gpu" if torch.cuda.is_available() else "cpu"
    if accelerator == "gpu":
        if not torch.cuda.is_available():
            raise RndfError(f"{setting}.accelerator=gpu: this machine has no CUDA device; use auto or cpu")
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")   # deterministic cuBLAS
    if devices == "auto":
        devices = 1
    elif isinstance(devices, int) or str(devices).isdigit():
        devices = int(devices)
        if devices < 1:
            raise RndfError(f"{setting}.devices={devices}: at least 1")
    else:
        devices = [int(d) for d in devices]
    n = devices if isinstance(devices, int) else len(devices)
    if n > 1 and strategy == "auto":
        strategy = "ddp"
    return {"accelerator": accelerator, "devices": devices, "strategy": strategy, "precision": precision}
