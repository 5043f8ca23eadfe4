"""The relation kinds' oracle placements where the generic task tests do not reach."""

from __future__ import annotations

import numpy as np

from rndf.objects.instance import list_instances
from rndf.tasks.relations import rest_on_relation
from rndf.tasks.spec import RelationSpec


def test_rest_on_stops_on_a_thin_floor_under_a_short_child(objects_dir, scene):
    """A bowl is shorter than the depth below the floor frame where the search starts, so it is
    clear of the container there too: it must rest on the floor, not under it."""
    rel = RelationSpec(kind="rest_on", parent_frame="floor", child_frame="bottom")
    heights = []
    for container in list_instances(objects_dir / "container"):
        for bowl in list_instances(objects_dir / "bowl"):
            placed = rest_on_relation(scene, container, bowl, rel, np.random.default_rng(0))
            floor, up = container.frame("floor")
            bottom = placed[:3, :3] @ bowl.frame("bottom")[0] + placed[:3, 3]
            heights.append(float((bottom - floor).dot(up)))
    assert min(heights) >= rel.clearance - 1e-6, heights
    # on the floor (within the collision shapes' margins) where the bowl fits between the walls
    assert min(heights) < rel.clearance + 0.005, heights
