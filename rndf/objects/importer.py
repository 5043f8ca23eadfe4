"""Import a directory of user meshes (e.g. a local ShapeNet copy) into the instance layout.

Each mesh is rotated to z-up, cleaned, rescaled, put on z = 0 and centred; if it is not a closed
solid after cleaning (open rims, single-sided walls, duplicate faces) it is solidified by a
visibility test with a thin shell (`rndf.sdf.solidify`). Collision parts come from CoACD.
Semantic frames come from per-category heuristics or from a `<stem>.frames.json` next to the mesh,
in the mesh's own coordinates.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

import numpy as np
import trimesh

from rndf.config_store import to_plain
from rndf.errors import ConfigError, MeshError
from rndf.io import atomic_dir, ensure_dir, rng_for, sha256_file
from rndf.objects.dataset import check_category, write_manifest
from rndf.objects.instance import write_instance
from rndf.objects.splits import SPLITS, split_counts, split_of
from rndf.sdf import signed_distance, solidify

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")
_UP = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1], "-x": [-1, 0, 0], "-y": [0, -1, 0],
       "-z": [0, 0, -1]}


def find_meshes(source_dir: str | Path) -> list[Path]:
    src = Path(source_dir)
    if not src.is_dir():
        raise ConfigError(f"mesh directory {src} does not exist or is not a directory")
    files = sorted(p for p in src.rglob("*") if p.suffix.lower() in MESH_SUFFIXES
                   and not p.name.endswith("_collision.obj"))
    if not files:
        raise MeshError(f"mesh directory {src} holds no meshes ({', '.join(MESH_SUFFIXES)})")
    return files


def up_rotation(up_axis: str) -> np.ndarray:
    from rndf.geometry import rotation_between

    if up_axis not in _UP:
        raise ConfigError(f"up_axis '{up_axis}' is not one of {', '.join(_UP)}")
    return rotation_between(np.asarray(_UP[up_axis], float), np.array([0.0, 0.0, 1.0]))


def clean_mesh(mesh: trimesh.Trimesh, path: Path) -> trimesh.Trimesh:
    v = np.asarray(mesh.vertices, float)
    if not np.isfinite(v).all():
        raise MeshError(f"{path}: vertices contain NaN or infinity")
    mesh = trimesh.Trimesh(v, mesh.faces, process=True, validate=True)
    mesh.update_faces(mesh.unique_faces())
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    extent = mesh.extents if len(mesh.vertices) else np.zeros(3)
    if len(mesh.faces) == 0 or mesh.area <= 0 or np.sort(extent)[1] <= 1e-9:
        raise MeshError(f"{path}: degenerate mesh (no area, or flat along two axes); nothing to import")
    trimesh.repair.fix_normals(mesh)
    return mesh


def is_solid(mesh: trimesh.Trimesh) -> bool:
    return bool(mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0)


def convex_parts(mesh: trimesh.Trimesh, coacd_cfg: dict, seed: int = 0
                 ) -> list[tuple[np.ndarray, np.ndarray]]:
    """CoACD convex decomposition of a closed solid (settings: `coacd_cfg`, CoACD's own names)."""
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(mesh.vertices, mesh.faces), preprocess_mode="off", seed=seed,
                            **dict(coacd_cfg))
    return [(np.asarray(v, float), np.asarray(f, np.int64)) for v, f in parts]


def _frames_from_sidecar(path: Path, to_canonical) -> dict | None:
    side = path.with_name(f"{path.stem}.frames.json")
    if not side.is_file():
        return None
    try:
        raw = json.loads(side.read_text())["frames"]
        return {k: to_canonical(np.asarray(f["origin"], float), np.asarray(f["axis"], float))
                for k, f in raw.items()}
    except (KeyError, TypeError, ValueError) as exc:
        raise MeshError(f"{side}: expected {{\"frames\": {{name: {{origin, axis}}}}}} ({exc})") from None


def _frame(origin, axis) -> dict:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return {"origin": [round(float(x), 7) for x in origin], "axis": [round(float(x), 7) for x in axis]}


def heuristic_frames(category: str, mesh: trimesh.Trimesh, path: Path) -> dict:
    """Frames from the canonical (z-up, base on z = 0) geometry alone."""
    v = mesh.vertices
    top = v[:, 2].max()
    rim_ring = v[v[:, 2] > top - 0.05 * top]
    cx, cy = rim_ring[:, :2].mean(0) if category == "mug" else (0.0, 0.0)
    if category in ("bowl", "mug"):
        frames = {"rim": _frame([cx, cy, top], [0, 0, 1]), "bottom": _frame([cx, cy, 0], [0, 0, -1])}
        if category == "mug":
            frames["handle"] = _mug_handle_frame(mesh, np.array([cx, cy]), path)
        return frames
    if category == "bottle":
        return {"top": _frame([0, 0, top], [0, 0, 1]), "bottom": _frame([0, 0, 0], [0, 0, -1])}
    if category == "container":
        zs = np.linspace(top, 0, 400)
        sd = signed_distance(v, mesh.faces, np.stack([np.zeros_like(zs), np.zeros_like(zs), zs], 1))
        hit = np.argmax(sd < 0) if (sd < 0).any() else len(zs) - 1
        return {"floor": _frame([0, 0, zs[hit]], [0, 0, 1])}
    raise MeshError(f"{path}: category {category} needs {path.stem}.frames.json beside the mesh "
                    "(its semantic frames, in the mesh's own coordinates)")


def _body_radius(scene, axis_xy: np.ndarray, direction: np.ndarray, z: np.ndarray, reach: float) -> np.ndarray:
    """The cup's outer radius at each height in `z`, away from the handle: rays cast inwards at the
    axis from `reach` away, in 10-degree steps more than 45 degrees from the handle's direction;
    where the first hits the surface, median over the directions (0 where none hits)."""
    import open3d as o3d

    ang = np.deg2rad(np.arange(50, 311, 10)) + np.arctan2(direction[1], direction[0])
    dirs = np.stack([np.cos(ang), np.sin(ang)], 1)
    Z, D = np.meshgrid(z, np.arange(len(ang)), indexing="ij")
    origins = np.concatenate([axis_xy + reach * dirs[D.ravel()], Z.ravel()[:, None]], 1)
    rays = np.concatenate([origins, np.concatenate([-dirs[D.ravel()], np.zeros((D.size, 1))], 1)], 1)
    t = scene.cast_rays(o3d.core.Tensor(rays.astype(np.float32)))["t_hit"].numpy().reshape(Z.shape)
    r = np.where(np.isfinite(t), reach - t, np.nan)
    out = np.nanmedian(np.where(np.isnan(r).all(1, keepdims=True), 0.0, r), axis=1)
    return np.nan_to_num(out)


def _mug_handle_frame(mesh: trimesh.Trimesh, axis_xy: np.ndarray, path: Path) -> dict:
    """Centre of the handle's hole: the most open point outside the cup's body that the mesh
    encloses in the handle's plane (a closed or lidded cup's inside, also enclosed, is not the hole)."""
    v = mesh.vertices
    rad = np.linalg.norm(v[:, :2] - axis_xy, axis=1)
    k = np.argmax(rad)
    direction = np.append((v[k, :2] - axis_xy) / rad[k], 0.0)
    normal = np.cross([0.0, 0.0, 1.0], direction)
    top = v[:, 2].max()
    s = np.linspace(0, rad[k], 80)
    z = np.linspace(0, top, 80)
    S, Z = np.meshgrid(s, z, indexing="ij")
    pts = np.stack([axis_xy[0] + S.ravel() * direction[0], axis_xy[1] + S.ravel() * direction[1],
                    Z.ravel()], 1)
    sd = signed_distance(v, mesh.faces, pts)
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(v.astype(np.float32)), o3d.core.Tensor(mesh.faces.astype(np.uint32)))
    enclosed = np.ones(len(pts), bool)
    for d in (direction, -direction, np.array([0, 0, 1.0]), np.array([0, 0, -1.0])):
        rays = np.concatenate([pts, np.broadcast_to(d, pts.shape)], 1).astype(np.float32)
        enclosed &= np.isfinite(scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy())
    body = _body_radius(scene, axis_xy, direction[:2], z, reach=2 * rad[k])
    outside_body = S.ravel() > body[np.tile(np.arange(len(z)), len(s))]   # S, Z are (s, z)-indexed
    score = np.where(enclosed & (sd > 0) & outside_body, sd, -np.inf)
    if not np.isfinite(score).any():
        raise MeshError(f"{path}: no handle hole found; give its frame in {path.stem}.frames.json")
    return _frame(pts[np.argmax(score)], normal)


def import_settings() -> dict:
    """conf/config.yaml's `objects.import` ({shell, coacd}): what `pipelines.make_objects` imports
    with, and what `import_mesh` / `import_directory` use for the settings they are not given."""
    from omegaconf import OmegaConf

    root = OmegaConf.load(Path(__file__).resolve().parents[2] / "conf" / "config.yaml")
    return to_plain(root.objects["import"])


def _given_or_conf(coacd_cfg: dict | None, shell: float | None) -> tuple[dict, float]:
    """`coacd_cfg` and `shell`, `import_settings()`'s where not given."""
    if coacd_cfg and shell is not None:
        return coacd_cfg, shell
    conf = import_settings()
    return coacd_cfg or conf["coacd"], conf["shell"] if shell is None else shell


# the units a mesh file is commonly written in, metres per unit
UNITS = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "in": 0.0254}


def guess_unit(height: float, height_range: Sequence[float], tolerance: float = 1.5) -> str | None:
    """The unit of UNITS that puts a mesh `height` (in its own units) within a factor `tolerance`
    of the category's `height_range` (metres), a metric one before inches; None when none does (a
    mesh normalised to a unit box, say, has no true size to keep)."""
    lo, hi = (float(x) for x in height_range)

    def off(metres: float) -> float:    # how far outside the range, as a log ratio
        return 0.0 if lo <= metres <= hi else min(abs(np.log(metres / lo)), abs(np.log(metres / hi)))

    # metric units first (decades apart, so at most one fits), inches only when none does
    for names in (("m", "dm", "cm", "mm"), ("in",)):
        name = min(names, key=lambda u: off(height * UNITS[u]))
        if off(height * UNITS[name]) <= np.log(tolerance):
            return name
    return None


def mesh_scale_for(mesh_scale, height_units: float, height: float, height_range: Sequence[float]
                   ) -> tuple[float, str]:
    """(metres per mesh unit, how it was chosen): a number as given; `auto`: the unit
    `guess_unit` finds, else the rescale; None: rescaled to `height` metres."""
    if mesh_scale is None or mesh_scale == "auto":
        unit = guess_unit(height_units, height_range) if mesh_scale == "auto" else None
        if unit is not None:
            return UNITS[unit], unit
        return height / height_units, "rescaled"
    try:
        return float(mesh_scale), "given"
    except (TypeError, ValueError):
        raise ConfigError(f"mesh_scale must be a number (metres per mesh unit), auto or null, "
                          f"not {mesh_scale!r}") from None


def import_mesh(path: Path, category: str, up_axis: str, mesh_scale: float | str | None,
                height: float, coacd_cfg: dict | None = None, shell: float | None = None,
                height_range: Sequence[float] | None = None) -> tuple[trimesh.Trimesh, list, dict, dict]:
    """One mesh, normalised, solidified when open (a `shell` thick) and decomposed by CoACD
    (`coacd_cfg`); None: `import_settings()`'s. `mesh_scale` as `mesh_scale_for` (`auto` needs the
    category's `height_range`)."""
    from rndf.objects.meshio import load_mesh

    coacd_cfg, shell = _given_or_conf(coacd_cfg, shell)
    mesh = clean_mesh(load_mesh(path), path)
    R = up_rotation(up_axis)
    v = mesh.vertices @ R.T
    scale, scaled_by = mesh_scale_for(mesh_scale, float(np.ptp(v[:, 2])), height,
                                      height_range if height_range is not None else (height, height))
    v = v * scale
    lo, hi = v.min(0), v.max(0)
    shift = -np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]])
    mesh = trimesh.Trimesh(v + shift, mesh.faces, process=True)
    repaired = not is_solid(mesh)
    if repaired:
        mesh = trimesh.Trimesh(*solidify(mesh.vertices, mesh.faces, shell), process=True)
        if not is_solid(mesh):
            raise MeshError(f"{path}: could not be made a closed solid even by solidifying")
    mesh.update_faces(mesh.nondegenerate_faces())

    def to_canonical(origin, axis):
        return _frame((R @ origin) * scale + shift, R @ axis)

    frames = _frames_from_sidecar(path, to_canonical) or heuristic_frames(category, mesh, path)
    parts = convex_parts(mesh, coacd_cfg)
    info = {"source_file": str(path), "source_sha256": sha256_file(path), "up_axis": up_axis,
            "mesh_scale": scale, "scaled_by": scaled_by, "repaired": repaired}
    return mesh, parts, frames, info


def import_key(category: str, source_dir: str | Path, **settings) -> str:
    """What an import of `source_dir` depends on: every mesh's and frames sidecar's bytes and the
    import settings (`import_directory`'s keyword arguments)."""
    from rndf.provenance import config_hash

    files = {}
    for path in find_meshes(source_dir):
        side = path.with_name(f"{path.stem}.frames.json")
        files[path.name] = [sha256_file(path), sha256_file(side) if side.is_file() else None]
    return config_hash({"category": category, "files": files, "settings": settings})


def cached_import(category: str, source_dir: str | Path, cache_dir: str | Path, **settings) -> Path:
    """The instances of `source_dir` imported with `settings` (`import_directory`'s keyword
    arguments), under `cache_dir/<key>/<category>`: imported once, reused while the meshes and
    the settings are the same (an import solidifies and decomposes every mesh: minutes)."""
    key = import_key(category, source_dir, **settings)
    out = Path(cache_dir) / key[:16]
    manifest = out / category / "manifest.json"
    if manifest.is_file() and json.loads(manifest.read_text())["source"].get("key") == key:
        return out / category
    import_directory(category, source_dir, out, **settings, key=key)
    return out / category


def import_directory(category: str, source_dir: str | Path, out_dir: str | Path, up_axis: str = "z",
                     mesh_scale: float | str | None = None, height_range: Sequence[float] = (0.1, 0.1),
                     test_fraction: float = 0.2, seed: int = 0, max_instances: int | None = None,
                     val_fraction: float = 0.1,
                     coacd_cfg: dict | None = None, shell: float | None = None, key: str | None = None) -> dict:
    """Import every mesh under `source_dir` into `out_dir/<category>/` (replacing it as a whole);
    `coacd_cfg`, `shell`: see `import_mesh`; `key`: `import_key`'s, kept in the manifest."""
    check_category(category)
    coacd_cfg, shell = _given_or_conf(coacd_cfg, shell)
    files = find_meshes(source_dir)
    if max_instances is not None:
        files = files[:max_instances]
    counts = split_counts(len(files), 0, 0, 0, val_fraction, test_fraction)
    ensure_dir(out_dir)
    names: dict[str, list[str]] = {s: [] for s in SPLITS}
    with atomic_dir(Path(out_dir) / category) as tmp:
        for i, path in enumerate(files):
            split = split_of(i, counts)
            height = float(rng_for(seed, category, path.name).uniform(*height_range))
            mesh, parts, frames, info = import_mesh(path, category, up_axis, mesh_scale, height,
                                                    coacd_cfg, shell, height_range)
            name = f"{category}_{i:04d}"
            write_instance(tmp, name, (mesh.vertices, mesh.faces), parts,
                           {"category": category, "split": split, "source": "import", "index": i,
                            "frames": frames, "params": info})
            names[split].append(name)
        manifest = write_manifest(tmp, category, {"kind": "import", "dir": str(source_dir),
                                                  "up_axis": up_axis, "seed": seed,
                                                  **({"key": key} if key else {})}, names)
    return manifest
