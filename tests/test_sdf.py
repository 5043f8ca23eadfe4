"""Signed distances: exact on analytic shapes, robust on open meshes, samples as specified."""

from __future__ import annotations

import numpy as np
import trimesh

from rndf.sdf import normalisation, sample_sdf, signed_distance, solidify


def test_sphere_signs_and_distances_to_1mm():
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.05)
    pts = np.random.default_rng(0).uniform(-0.1, 0.1, size=(20000, 3))
    true = np.linalg.norm(pts, axis=1) - 0.05
    d = signed_distance(sphere.vertices, sphere.faces, pts)
    far = np.abs(true) > 0.001
    assert np.all(np.sign(d[far]) == np.sign(true[far]))
    assert np.abs(d - true).max() < 0.001


def test_box_signs_and_distances_to_1mm():
    half = np.array([0.04, 0.025, 0.06])
    box = trimesh.creation.box(extents=2 * half)
    pts = np.random.default_rng(1).uniform(-0.1, 0.1, size=(20000, 3))
    q = np.abs(pts) - half
    true = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(1), 0)
    d = signed_distance(box.vertices, box.faces, pts)
    assert np.all(np.sign(d[np.abs(true) > 0.001]) == np.sign(true[np.abs(true) > 0.001]))
    assert np.abs(d - true).max() < 0.001


def _open_cup(radius=0.04, height=0.1) -> trimesh.Trimesh:
    """A cup modelled as one open surface: side and bottom, no top, no thickness."""
    cyl = trimesh.creation.cylinder(radius=radius, height=height, sections=48)
    cyl.apply_translation((0, 0, height / 2))
    return trimesh.Trimesh(cyl.vertices, cyl.faces[cyl.face_normals[:, 2] < 0.5])


def test_solidify_open_single_sided_cup_keeps_the_cavity_empty():
    cup = _open_cup()
    assert not cup.is_watertight
    v, f = solidify(cup.vertices, cup.faces, thickness=0.003)
    solid = trimesh.Trimesh(v, f)
    assert solid.is_watertight and solid.volume > 0 and len(solid.split()) == 1
    cavity = np.array([[0, 0, 0.02], [0, 0, 0.05], [0.02, 0, 0.08], [0, 0.03, 0.095]])
    outside = np.array([[0.1, 0, 0.05], [0, 0, -0.05], [0, 0, 0.2]])
    d = signed_distance(v, f, np.concatenate([cavity, outside]))
    assert np.all(d > 0.002), "cavity and exterior are free space, away from the wall"
    # distances away from the wall are the true distances minus half the shell
    assert abs(d[0] - (0.02 - 0.0015)) < 0.0015
    wall = np.array([[0.04, 0, 0.05], [0, 0, 0.0]])
    assert np.all(signed_distance(v, f, wall) < 0), "the wall itself became solid"


def test_solidify_closed_shell_with_small_hole_stays_filled():
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.05)
    keep = np.ones(len(sphere.faces), bool)
    keep[np.argmax(sphere.triangles_center[:, 2])] = False  # one missing triangle, ~3 mm across
    holed = trimesh.Trimesh(sphere.vertices, sphere.faces[keep])
    assert not holed.is_watertight
    v, f = solidify(holed.vertices, holed.faces, thickness=0.003)
    d = signed_distance(v, f, np.array([[0, 0, 0], [0.02, 0.01, -0.01], [0, 0, 0.1]]))
    assert d[0] < -0.04 and d[1] < -0.02 and d[2] > 0.04


def test_sdf_samples_lie_in_the_unit_sphere_with_half_near_the_surface():
    box = trimesh.creation.box(extents=(0.08, 0.05, 0.12))
    s = sample_sdf(box.vertices, box.faces, 20000, 0.5, (0.005, 0.02), np.random.default_rng(0))
    r = np.linalg.norm(s["points"], axis=1)
    assert s["points"].shape == (20000, 3) and s["sdf"].shape == (20000,)
    assert r.max() <= 1.0
    near = np.abs(s["sdf"]) < 0.05   # 2.5 sigma of the wider near-surface offsets
    assert 0.48 <= near.mean() <= 0.7
    centre, scale = normalisation(box.vertices)
    assert np.allclose(centre, 0) and np.isclose(scale, 1 / 0.12)
    # the normalised box has half extents (1/3, 5/24, 1/2): check signs against it
    half = np.array([0.04, 0.025, 0.06]) * scale
    q = np.abs(s["points"]) - half
    true = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(1), 0)
    assert np.abs(s["sdf"] - true).max() < 1e-3 * scale


def test_sdf_samples_are_deterministic():
    box = trimesh.creation.box(extents=(0.08, 0.05, 0.12))
    a = sample_sdf(box.vertices, box.faces, 5000, 0.5, (0.005, 0.02), np.random.default_rng(7))
    b = sample_sdf(box.vertices, box.faces, 5000, 0.5, (0.005, 0.02), np.random.default_rng(7))
    assert all(np.array_equal(a[k], b[k]) for k in a)
