"""Oracle relations from semantic frames: how demonstrations (and tests) place the child.

A relation is the child's canonical frame expressed in the parent's canonical frame (4x4); the
task's relation kind (`rndf.tasks.relations`) says how it is found.
"""

from __future__ import annotations

import numpy as np

from rndf.objects.instance import ObjectInstance
from rndf.sim.scene import Scene
from rndf.tasks.relations import RELATIONS, hang_relation, rest_on_relation
from rndf.tasks.spec import RelationSpec

__all__ = ["oracle_relation", "hang_relation", "rest_on_relation"]


def oracle_relation(scene: Scene, parent: ObjectInstance, child: ObjectInstance, rel: RelationSpec,
                    rng: np.random.Generator) -> np.ndarray:
    return RELATIONS[rel.kind].place(scene, parent, child, rel, rng)
