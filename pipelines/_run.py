"""What every stage entry point shares: user errors become one line and exit code 2."""

from __future__ import annotations

import sys
from typing import Callable, TypeVar

from omegaconf import DictConfig

from rndf.errors import RndfError

T = TypeVar("T")


def run_stage(name: str, fn: Callable[[DictConfig], T], cfg: DictConfig) -> T:
    try:
        return fn(cfg)
    except RndfError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        sys.exit(2)
