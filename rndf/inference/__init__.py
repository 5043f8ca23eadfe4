"""Test-time optimisation with NDFs: frame localisation (spec A2) and relational inference (Eq. 5-6)."""

from rndf.inference.localize import LocalizationResult, localize_frame, procrustes_init
from rndf.inference.relation import (LocalizeSettings, Relation, RelationTargets, build_targets,
                                     infer_relation)

__all__ = ["LocalizationResult", "localize_frame", "procrustes_init", "LocalizeSettings", "Relation",
           "RelationTargets", "build_targets", "infer_relation"]
