"""Test-time optimisation with NDFs: frame localisation (spec A2)."""

from rndf.inference.localize import LocalizationResult, localize_frame, procrustes_init

__all__ = ["LocalizationResult", "localize_frame", "procrustes_init"]
