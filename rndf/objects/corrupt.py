"""Meshes corrupted the way real assets come, then repaired the way the importer repairs them.

Real meshes (scans, CAD exports, web assets) are faceted, open at the bottom or the rim,
single-sided, or holed; `rndf.objects.importer` turns them into closed solids by `rndf.sdf.solidify`.
Training descriptors on generated meshes alone teaches them what the generators vary and nothing
of this. `corrupt_visual` gives a generated instance's visual mesh one such defect and repairs it
with the importer's solidify, so a fraction of the training and validation instances
(`objects.corruption` in conf/config.yaml) look like imported ones. Physics keeps the clean convex
parts: the defects are what a camera sees, not what a body is.

    v, f, info = corrupt_visual(v, f, "open_bottom", rng, shell=0.003)
"""

from __future__ import annotations

import numpy as np

from rndf.errors import ConfigError

KINDS = ("faceted", "open_bottom", "open_rim", "holes")


def _without_faces(verts, faces, drop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mesh less the faces in `drop` (a mask) and the vertices only they used."""
    import trimesh

    mesh = trimesh.Trimesh(np.asarray(verts, float), np.asarray(faces), process=False)
    mesh.update_faces(~drop)
    mesh.remove_unreferenced_vertices()
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def _face_geometry(verts, faces) -> tuple[np.ndarray, np.ndarray]:
    """(centres, unit normals) of the faces."""
    import trimesh

    mesh = trimesh.Trimesh(np.asarray(verts, float), np.asarray(faces), process=False)
    return mesh.triangles_center, mesh.face_normals


def faceted(verts, faces, rng: np.random.Generator, min_faces: int = 150, max_faces: int = 600):
    """Quadric decimation to a few hundred triangles (Open3D): low-poly assets."""
    import open3d as o3d

    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(np.asarray(verts, float)),
                                     o3d.utility.Vector3iVector(np.asarray(faces, np.int32)))
    target = int(rng.integers(min_faces, max_faces + 1))
    out = mesh.simplify_quadric_decimation(target_number_of_triangles=target)
    return np.asarray(out.vertices, float), np.asarray(out.triangles, np.int64), {"faces": target}


def open_bottom(verts, faces, rng: np.random.Generator):
    """The downward faces of the base removed: a mesh modelled without its underside."""
    centre, n = _face_geometry(verts, faces)
    lo = np.asarray(verts)[:, 2].min()
    cut = lo + float(rng.uniform(0.001, 0.004))
    return (*_without_faces(verts, faces, (n[:, 2] < -0.7) & (centre[:, 2] < cut)), {"cut_z": cut - lo})


def open_rim(verts, faces, rng: np.random.Generator):
    """A band below the top removed: a rim left open, a wall with one side only near it."""
    centre, _ = _face_geometry(verts, faces)
    hi = np.asarray(verts)[:, 2].max()
    band = float(rng.uniform(0.002, 0.006))
    return (*_without_faces(verts, faces, centre[:, 2] >= hi - band), {"band": band})


def holes(verts, faces, rng: np.random.Generator, n_range=(2, 6), radius_range=(0.003, 0.008)):
    """Small patches removed around random surface points: scan holes."""
    centre, _ = _face_geometry(verts, faces)
    n = int(rng.integers(n_range[0], n_range[1] + 1))
    seeds = centre[rng.choice(len(centre), n, replace=False)]
    radius = rng.uniform(*radius_range, size=n)
    d = np.linalg.norm(centre[:, None] - seeds[None], axis=2)
    return (*_without_faces(verts, faces, (d < radius[None]).any(1)), {"holes": n})


CORRUPTIONS = {"faceted": faceted, "open_bottom": open_bottom, "open_rim": open_rim, "holes": holes}


def corrupt_visual(verts: np.ndarray, faces: np.ndarray, kind: str, rng: np.random.Generator,
                   shell: float = 0.003) -> tuple[np.ndarray, np.ndarray, dict]:
    """`kind`'s defect on the mesh, then the importer's repair when the result is not a closed
    solid (`rndf.sdf.solidify` with a `shell` metres thick). Returns (verts, faces, what was done)."""
    import trimesh

    from rndf.objects.importer import is_solid
    from rndf.sdf import solidify

    if kind not in CORRUPTIONS:
        raise ConfigError(f"unknown mesh corruption '{kind}'; choose one of {', '.join(KINDS)}")
    v, f, info = CORRUPTIONS[kind](verts, faces, rng)
    info = {"kind": kind, **{k: float(x) if isinstance(x, float) else x for k, x in info.items()}}
    mesh = trimesh.Trimesh(v, f, process=True)
    if is_solid(mesh):
        return np.asarray(mesh.vertices), np.asarray(mesh.faces), {**info, "repaired": False}
    v, f = solidify(np.asarray(mesh.vertices), np.asarray(mesh.faces), shell)
    if not is_solid(trimesh.Trimesh(v, f, process=True)):
        # the repair left a non-manifold surface (marching cubes' ambiguous cells): the SDF needs
        # a closed solid, so the instance keeps its clean mesh
        return np.asarray(verts), np.asarray(faces), {**info, "repaired": False, "kept_clean": True}
    return v, f, {**info, "repaired": True}
