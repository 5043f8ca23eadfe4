"""Patch Match's registration: the seeded RANSAC recovers a known motion and repeats itself."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rndf.baselines.patch_match import (PreparedCloud, kabsch, mutual_matches, register,
                                        seeded_ransac)
from rndf.errors import RndfError
from rndf.geometry import transform_points


def _object(rng, n=4000):
    """A lumpy closed surface (no symmetry for the registration to confuse), ~5 cm across."""
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = 0.05 * (1 + 0.25 * np.sin(3 * d[:, 0] + 1) * np.cos(2 * d[:, 1]) + 0.15 * np.sin(5 * d[:, 2] + 0.5 * d[:, 0]))
    return d * r[:, None]


def _moved(points, rng):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.normal(size=3) * 0.8).as_matrix()
    T[:3, 3] = rng.uniform(-0.2, 0.2, 3)
    return transform_points(T, points), T


def test_kabsch_recovers_a_rigid_motion_without_reflection():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(2, 10, 3))
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([0.3, -1.0, 0.5]).as_matrix()
    T[:3, 3] = [0.1, 0.2, -0.3]
    got = kabsch(src, transform_points(T, src))
    assert np.allclose(got, T, atol=1e-9)
    assert np.allclose(np.linalg.det(got[:, :3, :3]), 1.0)


def test_mutual_matches_keep_only_pairs_that_choose_each_other():
    a = np.array([[0.0], [1.0], [5.0]])
    b = np.array([[0.1], [0.2], [5.1]])
    assert mutual_matches(a, b).tolist() == [[0, 0], [2, 2]]
    # too few mutual pairs: every source point with its nearest target
    assert mutual_matches(a, b, min_share=0.9).tolist() == [[0, 0], [1, 1], [2, 2]]


def test_seeded_ransac_recovers_the_motion_and_gives_the_same_pose_twice():
    rng = np.random.default_rng(3)
    source = _object(rng)
    target, T = _moved(source + rng.normal(scale=5e-4, size=source.shape), rng)
    first = register(source, target, voxel=0.005, seed=7, ransac_iters=4000, ransac="seeded")
    again = register(source, target, voxel=0.005, seed=7, ransac_iters=4000, ransac="seeded")
    # the RANSAC's pose repeats exactly; Open3D's ICP after it sums in parallel threads (rounding)
    src, tgt = PreparedCloud(source, 0.005), PreparedCloud(target, 0.005)
    matches = mutual_matches(src.features, tgt.features)
    coarse = [seeded_ransac(src.points, tgt.points, matches, 0.0075, 4000, 7) for _ in range(2)]
    assert np.array_equal(coarse[0], coarse[1]) and not np.array_equal(coarse[0], np.eye(4))
    assert np.allclose(first.transform, again.transform, rtol=0, atol=1e-12)
    assert first.fitness > 0.9
    moved = transform_points(first.transform, source)
    truth = transform_points(T, source)
    assert np.median(np.linalg.norm(moved - truth, axis=1)) < 0.001
    with pytest.raises(RndfError, match="ransac must be one of"):
        register(source, target, ransac="fast")
    # clouds prepared once register as the raw clouds do (a demo meets every trial)
    prepared = register(src, tgt, voxel=0.005, seed=7, ransac_iters=4000, ransac="seeded")
    assert np.allclose(prepared.transform, first.transform, rtol=0, atol=1e-9) and prepared.fitness == first.fitness
    with pytest.raises(RndfError, match="prepared at voxel 0.005 registered at voxel 0.01"):
        register(src, tgt, voxel=0.01)
