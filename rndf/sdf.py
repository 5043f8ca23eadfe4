"""Signed distances to meshes (Open3D raycasting) and per-shape SDF training samples.

Convention: negative inside, positive outside, metres (or normalised units for normalised shapes).
"""

from __future__ import annotations

import numpy as np
import open3d as o3d
from scipy import ndimage

from rndf.errors import MeshError


def _scene(verts: np.ndarray, faces: np.ndarray) -> o3d.t.geometry.RaycastingScene:
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(np.asarray(verts, np.float32)),
                        o3d.core.Tensor(np.asarray(faces, np.uint32)))
    return scene


def signed_distance(verts: np.ndarray, faces: np.ndarray, points: np.ndarray,
                    nsamples: int = 3) -> np.ndarray:
    """Signed distance of `points` to a watertight mesh; the sign is voted over `nsamples` rays."""
    scene = _scene(verts, faces)
    q = o3d.core.Tensor(np.asarray(points, np.float32))
    return scene.compute_signed_distance(q, nsamples=nsamples).numpy().astype(np.float32)


def unsigned_distance(verts: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    scene = _scene(verts, faces)
    return scene.compute_distance(o3d.core.Tensor(np.asarray(points, np.float32))).numpy()


def solidify(verts: np.ndarray, faces: np.ndarray, thickness: float, resolution: int = 96
             ) -> tuple[np.ndarray, np.ndarray]:
    """A watertight solid for a mesh that may be open, single-sided or self-overlapping.

    Inside test by visibility, like scanning the object from every side: on a voxel grid, the space
    farther than thickness/2 from every triangle is flood-filled from the grid border; what the
    fill cannot reach is enclosed, hence solid. Every surface also gets a shell of `thickness`, so
    a single-sided wall becomes a thin solid wall and gaps narrower than the shell close. Returns
    the marching-cubes surface of that solid.
    """
    from skimage.measure import marching_cubes

    lo, hi = verts.min(0), verts.max(0)
    pad = thickness * 2
    spacing = float((hi - lo).max() + 2 * pad) / resolution
    if thickness < 2 * spacing:
        spacing = thickness / 2
    axes = [np.arange(lo[i] - pad, hi[i] + pad + spacing, spacing) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    udf = unsigned_distance(verts, faces, grid.reshape(-1, 3)).reshape(grid.shape[:3])
    free = udf > thickness / 2
    labels, _ = ndimage.label(free)
    border = np.unique(np.concatenate([labels[[0, -1]].ravel(), labels[:, [0, -1]].ravel(),
                                       labels[:, :, [0, -1]].ravel()]))
    outside = np.isin(labels, border[border > 0])
    # field > 0 in the solid: the shell near surfaces plus every enclosed region
    field = np.where(outside, thickness / 2 - udf, np.maximum(thickness / 2 - udf, spacing))
    if field.max() <= 0:
        raise MeshError("mesh encloses no volume even as a thin shell")
    mv, mf, _, _ = marching_cubes(field.astype(np.float32), level=0.0, spacing=(spacing,) * 3)
    mv = mv + np.array([a[0] for a in axes])
    # marching_cubes orients faces towards increasing field (inwards here): flip to outward
    return mv.astype(np.float64), mf[:, ::-1].astype(np.int64)


def normalisation(verts: np.ndarray) -> tuple[np.ndarray, float]:
    """Centre (bounding-box centre) and scale that map the shape into a unit bounding box."""
    lo, hi = verts.min(0), verts.max(0)
    return (lo + hi) / 2, float(1.0 / (hi - lo).max())


def sample_sdf(verts: np.ndarray, faces: np.ndarray, n_points: int, near_fraction: float,
               near_sigmas: tuple[float, ...], rng: np.random.Generator) -> dict[str, np.ndarray]:
    """M signed-distance samples of a watertight shape normalised to a unit bounding box.

    About `near_fraction` of the points are surface samples offset by Gaussian noise (one sigma
    per equal share), the rest uniform in the unit sphere; all lie inside the unit sphere.
    """
    import trimesh

    centre, scale = normalisation(verts)
    nv = (verts - centre) * scale
    mesh = trimesh.Trimesh(nv, faces, process=False)
    n_near = int(round(n_points * near_fraction))
    n_uniform = n_points - n_near
    surf, _ = trimesh.sample.sample_surface(mesh, n_near, seed=int(rng.integers(2**31)))
    sig = np.repeat(np.asarray(near_sigmas, float), -(-n_near // len(near_sigmas)))[:n_near]
    near = surf + rng.normal(size=(n_near, 3)) * sig[:, None]
    d = rng.normal(size=(n_uniform, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    uniform = d * rng.uniform(0, 1, size=(n_uniform, 1)) ** (1 / 3)
    pts = np.concatenate([near, uniform])
    norms = np.linalg.norm(pts, axis=1, keepdims=True)
    pts = np.where(norms > 1.0, pts / norms * 0.999, pts)
    sdf = signed_distance(nv, faces, pts)
    return {"points": pts.astype(np.float32), "sdf": sdf.astype(np.float32),
            "centre": centre.astype(np.float64), "scale": np.float64(scale)}
