"""Reading and writing the mesh files of an object instance (Wavefront OBJ, metres)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import trimesh
from manifold3d import Manifold

from rndf.errors import MeshError
from rndf.io import stable_round


def manifold_arrays(solid: Manifold) -> tuple[np.ndarray, np.ndarray]:
    mesh = solid.to_mesh()
    return np.asarray(mesh.vert_properties[:, :3], np.float64), np.asarray(mesh.tri_verts, np.int64)


def obj_text(parts: list[tuple[np.ndarray, np.ndarray]], names: list[str] | None = None) -> str:
    """OBJ text for one or more (vertices, faces) parts; several parts become several `o` objects."""
    out = io.StringIO()
    out.write("# rndf object mesh, metres, z up\n")
    offset = 1
    for k, (verts, faces) in enumerate(parts):
        if names is not None:
            out.write(f"o {names[k]}\n")
        for v in stable_round(verts, 7):
            out.write(f"v {v[0]:.7f} {v[1]:.7f} {v[2]:.7f}\n")
        for f in faces:
            out.write(f"f {f[0] + offset} {f[1] + offset} {f[2] + offset}\n")
        offset += len(verts)
    return out.getvalue()


def load_mesh(path: str | Path) -> trimesh.Trimesh:
    """Load any mesh file trimesh reads as one triangle mesh, with clear errors."""
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"mesh file {path} does not exist")
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise MeshError(f"mesh file {path} cannot be read ({type(exc).__name__}: {exc})") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise MeshError(f"mesh file {path} holds no triangles; export it with faces")
    return loaded


def load_obj_parts(path: str | Path) -> list[trimesh.Trimesh]:
    """The `o` objects of a collision OBJ as separate meshes."""
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"collision mesh {path} does not exist")
    scene = trimesh.load(path, force="scene", process=False, group_material=False, split_object=True)
    parts = list(scene.geometry.values()) if isinstance(scene, trimesh.Scene) else [scene]
    if not parts:
        raise MeshError(f"collision mesh {path} holds no parts")
    return parts
