"""Generated meshes with the defects of real assets, repaired as the importer repairs them."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from rndf.errors import ConfigError
from rndf.objects.corrupt import KINDS, corrupt_visual
from rndf.objects.dataset import make_procedural
from rndf.objects.generators import generate
from rndf.objects.importer import is_solid
from rndf.objects.instance import list_instances
from rndf.objects.meshio import manifold_arrays


@pytest.mark.parametrize("kind", KINDS)
def test_each_defect_is_repaired_into_a_closed_solid_of_the_same_extent(kind, ranges):
    v, f = manifold_arrays(generate("mug", ranges["mug"], np.random.default_rng(0)).visual)
    v2, f2, info = corrupt_visual(v, f, kind, np.random.default_rng(1), shell=0.003)
    clean, bad = trimesh.Trimesh(v, f), trimesh.Trimesh(v2, f2)
    assert is_solid(bad) and info["kind"] == kind and not info.get("kept_clean")
    assert np.abs(bad.bounds - clean.bounds).max() <= 0.003     # the shell's thickness at most
    if kind == "faceted":
        assert not info["repaired"] and len(f2) < len(f)
    else:                                                         # opened: not solid until repaired
        assert info["repaired"] and not np.array_equal(v2, v)


def test_corruption_changes_the_chosen_visuals_only(tmp_path, ranges):
    counts = {"train": 3, "val": 1, "test": 1}
    make_procedural("bowl", ranges["bowl"], tmp_path / "clean", counts, seed=0)
    spec = {"fraction": 1.0, "splits": ["train"], "kinds": ["open_rim"], "shell": 0.003}
    manifest = make_procedural("bowl", ranges["bowl"], tmp_path / "bad", counts, seed=0, corruption=spec)
    assert manifest["source"]["corruption"] == spec
    for a, b in zip(list_instances(tmp_path / "clean" / "bowl"), list_instances(tmp_path / "bad" / "bowl")):
        assert a.meta["params"] == b.meta["params"] and a.meta["frames"] == b.meta["frames"]
        assert a.collision_path.read_bytes() == b.collision_path.read_bytes()     # physics stays clean
        corrupted = b.meta["split"] == "train"
        assert ("corruption" in b.meta) == corrupted
        assert (a.visual_path.read_bytes() != b.visual_path.read_bytes()) == corrupted


def test_an_unknown_defect_is_a_clear_error(ranges):
    v, f = manifold_arrays(generate("bowl", ranges["bowl"], np.random.default_rng(0)).visual)
    with pytest.raises(ConfigError, match="unknown mesh corruption 'dents'; choose one of faceted, open_bottom"):
        corrupt_visual(v, f, "dents", np.random.default_rng(0))
