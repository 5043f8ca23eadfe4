"""Procedural instances are closed single solids, their convex parts match, frames are usable."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest
import trimesh
from manifold3d import Manifold

from rndf import CATEGORIES
from rndf.errors import ConfigError
from rndf.objects.generators import generate
from rndf.objects.meshio import manifold_arrays
from rndf.objects.shape import union
from rndf.sdf import signed_distance

SEEDS = range(6)
REQUIRED_FRAMES = {"mug": {"handle", "rim", "bottom"}, "bowl": {"rim", "bottom"},
                   "bottle": {"top", "bottom"}, "rack": {"peg_base", "peg_tip"},
                   "container": {"floor"}}


def _inside_parts(parts: list[Manifold], pts: np.ndarray) -> np.ndarray:
    inside = np.zeros(len(pts), bool)
    for part in parts:
        v, f = manifold_arrays(part)
        inside |= signed_distance(v, f, pts) < 0
    return inside


# the ranges that widen the generators (real objects' foot rings, recessed bases, caps, square-ish
# handles); their defaults are zero-width, giving the shapes the other ranges alone give
WIDENED = {"mug": {"handle_squareness": [2.0, 6.0], "base_recess": [0.0, 0.006], "foot_width": [0.003, 0.012]},
           "bowl": {"foot_height": [0.003, 0.012]}, "bottle": {"punt": [0.002, 0.02], "cap_height": [0.002, 0.02]},
           "container": {"round": [0.5, 1.0]}}
SHAPES = [(c, False) for c in CATEGORIES] + [(c, True) for c in WIDENED]


def _ranges(ranges, category, widened):
    return {**ranges[category], **(WIDENED[category] if widened else {})}


@pytest.mark.parametrize("category, widened", SHAPES)
def test_instances_are_single_watertight_solids(category, widened, ranges):
    for seed in SEEDS:
        shape = generate(category, _ranges(ranges, category, widened), np.random.default_rng(seed), 48, 16)
        v, f = manifold_arrays(shape.visual)
        mesh = trimesh.Trimesh(v, f, process=False)
        assert mesh.is_watertight and mesh.is_winding_consistent, (category, seed)
        assert mesh.volume > 1e-6, (category, seed)
        assert len(shape.visual.decompose()) == 1 and len(mesh.split(only_watertight=False)) == 1
        assert abs(v[:, 2].min()) < 1e-6, "canonical frame: the base rests on z = 0"
        assert set(shape.frames) == REQUIRED_FRAMES[category]


@pytest.mark.parametrize("category, widened", SHAPES)
def test_convex_parts_reproduce_the_visual_solid(category, widened, ranges):
    rng = np.random.default_rng(123)
    for seed in SEEDS[:3]:
        shape = generate(category, _ranges(ranges, category, widened), np.random.default_rng(seed), 48, 16)
        for part in shape.parts:
            pv, pf = manifold_arrays(part)
            assert trimesh.Trimesh(pv, pf).is_convex
        v, f = manifold_arrays(shape.visual)
        vol_ratio = union(shape.parts).volume() / shape.visual.volume()
        assert 0.9 <= vol_ratio <= 1.1, (category, seed, vol_ratio)
        lo, hi = v.min(0) - 0.005, v.max(0) + 0.005
        pts = rng.uniform(lo, hi, size=(40000, 3))
        in_visual = signed_distance(v, f, pts) < 0
        in_parts = _inside_parts(shape.parts, pts)
        # thin revolved walls (3-7 mm) with 16 collision segments against 48 visual ones keep
        # IoU above 0.8; solid shapes are near 0.99
        iou = (in_visual & in_parts).sum() / (in_visual | in_parts).sum()
        assert iou >= 0.8, (category, seed, iou)
        assert (in_visual == in_parts).mean() >= 0.95


def _widened_mug(ranges) -> dict:
    """Mug ranges with square-ish handles and recessed bases on foot rings."""
    return _ranges(ranges, "mug", True)


def test_widened_mugs_stand_on_a_foot_ring_around_a_recessed_base(ranges):
    for seed in SEEDS:
        shape = generate("mug", _widened_mug(ranges), np.random.default_rng(seed), 48, 16)
        assert shape.visual.genus() == 1, f"seed {seed}"
        recess = shape.params["base_recess_used"]
        v, _ = manifold_arrays(shape.visual)
        centre = v[np.linalg.norm(v[:, :2], axis=1) < 0.003]
        assert np.isclose(v[:, 2].min(), 0.0) and np.isclose(centre[:, 2].min(), recess, atol=1e-9)


@pytest.mark.parametrize("category, key, frame", [("bowl", "foot_height", "rim"), ("bottle", "punt", "top")])
def test_widened_bowls_and_bottles_keep_their_frames_on_the_new_geometry(category, key, frame, ranges):
    for seed in SEEDS:
        shape = generate(category, _ranges(ranges, category, True), np.random.default_rng(seed), 48, 16)
        v, _ = manifold_arrays(shape.visual)
        centre = v[np.linalg.norm(v[:, :2], axis=1) < 1e-6]
        assert np.isclose(centre[:, 2].min(), shape.params[key], atol=1e-9), f"seed {seed}"   # the raised underside
        assert np.isclose(shape.frames[frame].origin[2], v[:, 2].max()), f"seed {seed}"


@pytest.mark.parametrize("widened", [False, True])
def test_mug_handle_hole_passes_a_1cm_rod(ranges, widened):
    for seed in SEEDS:
        shape = generate("mug", _widened_mug(ranges) if widened else ranges["mug"], np.random.default_rng(seed), 48, 16)
        origin, axis = shape.frames["handle"].origin, shape.frames["handle"].axis
        assert abs(np.linalg.norm(axis) - 1) < 1e-9
        # a 1 cm diameter rod, 30 cm long, along the handle axis through the hole centre
        rod = Manifold.cylinder(0.3, 0.005, 0.005, 24).translate((0, 0, -0.15))
        rod = rod.rotate((90.0, 0.0, 0.0)).translate(tuple(origin))  # z -> y (the handle axis)
        assert (rod ^ shape.visual).volume() < 1e-12, f"seed {seed}: rod hits the mug"
        # ... and the hole really is enclosed by the handle: in the handle plane every ray hits it
        v, f = manifold_arrays(shape.visual)
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(f.astype(np.uint32)))
        dirs = [(1, 0, 0), (-1, 0, 0), (0, 0, 1), (0, 0, -1), (0.7, 0, 0.7), (0.7, 0, -0.7)]
        rays = np.array([[*origin, *d] for d in dirs], np.float32)
        t_hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy()
        assert np.isfinite(t_hit).all(), f"seed {seed}: the handle does not enclose its hole"
        assert np.all(t_hit >= 0.005), f"seed {seed}: less than 5 mm of clearance in the hole"


def test_instances_differ_within_a_category(ranges):
    for category in CATEGORIES:
        shapes = [generate(category, ranges[category], np.random.default_rng(s)) for s in SEEDS]
        volumes = np.array([s.visual.volume() for s in shapes])
        assert volumes.std() / volumes.mean() > 0.1, category
        extents = np.array([np.ptp(manifold_arrays(s.visual)[0], axis=0) for s in shapes])
        assert (extents.max(0) / extents.min(0)).max() > 1.2, category


def test_frames_sit_on_the_geometry(ranges):
    for seed in SEEDS:
        rack = generate("rack", ranges["rack"], np.random.default_rng(seed))
        tilt = np.degrees(np.arccos(rack.frames["peg_tip"].axis[2]))
        assert 40 - 1e-6 <= tilt <= 50 + 1e-6
        v, f = manifold_arrays(rack.visual)
        base = rack.frames["peg_base"].origin
        d = signed_distance(v, f, np.stack([base, rack.frames["peg_tip"].origin]))
        assert d[0] < 0, "peg base lies inside the peg where it leaves the pole"
        assert abs(d[1]) < 1e-3, "peg tip lies on the tip face"
        box = generate("container", ranges["container"], np.random.default_rng(seed))
        v, f = manifold_arrays(box.visual)
        floor = box.frames["floor"].origin
        assert abs(signed_distance(v, f, floor[None])[0]) < 1e-4


def test_unknown_category_is_a_clear_error(ranges):
    with pytest.raises(ConfigError, match="unknown category 'teapot'"):
        generate("teapot", ranges["mug"], np.random.default_rng(0))


def test_missing_range_is_a_clear_error(ranges):
    bad = {k: v for k, v in ranges["mug"].items() if k != "wall"}
    with pytest.raises(ConfigError, match="'wall' missing"):
        generate("mug", bad, np.random.default_rng(0))


GENUS = {"mug": 1, "bowl": 0, "bottle": 0, "rack": 0, "container": 0}


def _dataset_instances(category, ranges, seeds, n):
    from rndf.io import rng_for

    for seed in seeds:
        for i in range(n):
            yield seed, i, generate(category, ranges[category], rng_for(seed, category, i), 48, 16)


@pytest.mark.parametrize("widened", [False, True])
def test_every_mug_handle_closes_a_loop(ranges, widened_ranges, widened):
    """A wall that narrows downwards once left the handle's lower end short of it: a hook, genus 0
    (seed 0: instances 18, 53, 72, 81 and 83 of 100); a handle taller than a low widened cup once
    ended above its rim (11 of 500). Each handle now closes its loop."""
    for seed, i, shape in _dataset_instances("mug", widened_ranges if widened else ranges, (0, 1), 100):
        assert shape.visual.genus() == 1 and len(shape.visual.decompose()) == 1, (seed, i)


@pytest.mark.slow      # ~4 min: 500 instances per category over 5 seeds, as the data stages draw them
@pytest.mark.parametrize("widened", [False, True])
@pytest.mark.parametrize("category", CATEGORIES)
def test_500_instances_per_category_are_one_watertight_body_of_the_right_genus(category, widened, ranges,
                                                                                widened_ranges):
    for seed, i, shape in _dataset_instances(category, widened_ranges if widened else ranges, range(5), 100):
        v, f = manifold_arrays(shape.visual)
        mesh = trimesh.Trimesh(v, f, process=False)
        assert mesh.is_watertight and len(mesh.split(only_watertight=False)) == 1, (category, seed, i)
        assert shape.visual.genus() == GENUS[category], (category, seed, i, shape.visual.genus())
