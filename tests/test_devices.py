"""`eval.device` and friends: auto falls back to the CPU; a missing or unknown device is named."""

from __future__ import annotations

import pytest
import torch

from rndf.devices import resolve_device
from rndf.errors import RndfError


def test_auto_is_a_gpu_when_there_is_one_else_the_cpu():
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    assert resolve_device("CPU") == torch.device("cpu")


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a GPU")
def test_asking_for_a_gpu_without_one_says_what_to_use():
    with pytest.raises(RndfError, match=r"eval.device=cuda: this machine has no CUDA device .* use eval.device=auto or cpu"):
        resolve_device("cuda", "eval.device")


def test_an_unknown_device_is_refused_by_name():
    for spec in ("gpu0", "mps"):
        with pytest.raises(RndfError, match=f"eval.device={spec}"):
            resolve_device(spec, "eval.device")
