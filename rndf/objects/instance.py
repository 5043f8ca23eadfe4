"""An object instance on disk: `<name>.obj`, `<name>_collision.obj`, `<name>.json`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import json
import numpy as np
import trimesh

from rndf.errors import MeshError
from rndf.io import dumps_json, write_text
from rndf.objects.meshio import manifold_arrays, obj_text
from rndf.objects.shape import Shape


@dataclass(frozen=True)
class ObjectInstance:
    """Paths and metadata of one instance; what the simulator and the data stages consume."""

    name: str
    category: str
    visual_path: Path
    collision_path: Path
    meta: dict

    @property
    def frames(self) -> dict[str, dict]:
        return self.meta["frames"]

    def frame(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        if name not in self.frames:
            raise MeshError(f"{self.name} ({self.category}) has no frame '{name}'; "
                            f"it has {', '.join(sorted(self.frames))}")
        f = self.frames[name]
        return np.asarray(f["origin"], float), np.asarray(f["axis"], float)

    @classmethod
    def load(cls, json_path: str | Path) -> "ObjectInstance":
        json_path = Path(json_path)
        try:
            meta = json.loads(json_path.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise MeshError(f"object metadata {json_path} cannot be read ({exc})") from None
        name = json_path.stem
        inst = cls(name, meta["category"], json_path.with_name(f"{name}.obj"),
                   json_path.with_name(f"{name}_collision.obj"), meta)
        for p in (inst.visual_path, inst.collision_path):
            if not p.is_file():
                raise MeshError(f"{json_path} names mesh {p.name}, which is missing; regenerate objects")
        return inst


def list_instances(category_dir: str | Path, split: str | None = None) -> list[ObjectInstance]:
    """Instances under a category directory, sorted by name, optionally one split only (the test
    split only inside `rndf.objects.splits.reading_test_split`)."""
    from rndf.objects.splits import check_split, guard_split_read

    category_dir = Path(category_dir)
    if split is not None:
        guard_split_read(check_split(split), f"instances of {category_dir}")
    if not category_dir.is_dir():
        raise MeshError(f"object directory {category_dir} does not exist; run make_objects first")
    out = []
    for p in sorted(category_dir.glob("*.json")):
        if p.name == "manifest.json":
            continue
        inst = ObjectInstance.load(p)
        if split is None or inst.meta.get("split") == split:
            out.append(inst)
    if not out:
        raise MeshError(f"no object instances{f' in split {split}' if split else ''} under {category_dir}")
    return out


def mesh_stats(verts: np.ndarray, faces: np.ndarray) -> dict:
    tm = trimesh.Trimesh(verts, faces, process=False)
    lo, hi = verts.min(0), verts.max(0)
    return {"volume": float(tm.volume), "center_of_mass": [float(v) for v in tm.center_mass],
            "bounds": [[float(v) for v in lo], [float(v) for v in hi]], "watertight": bool(tm.is_watertight)}


def write_instance(out_dir: Path, name: str, visual: tuple[np.ndarray, np.ndarray],
                   parts: list[tuple[np.ndarray, np.ndarray]], meta: dict) -> ObjectInstance:
    """Write the three files of an instance (each atomically); metadata goes last."""
    write_text(out_dir / f"{name}.obj", obj_text([visual]))
    write_text(out_dir / f"{name}_collision.obj",
               obj_text(parts, names=[f"part_{k:03d}" for k in range(len(parts))]))
    meta = {**meta, **mesh_stats(*visual), "n_collision_parts": len(parts)}
    write_text(out_dir / f"{name}.json", dumps_json(meta))
    return ObjectInstance(name, meta["category"], out_dir / f"{name}.obj",
                          out_dir / f"{name}_collision.obj", meta)


def write_shape(out_dir: Path, name: str, shape: Shape, extra_meta: dict,
                visual: tuple[np.ndarray, np.ndarray] | None = None) -> ObjectInstance:
    """A generated instance; `visual` (verts, faces) replaces the shape's visual mesh (a corrupted one)."""
    meta = {"category": shape.category,
            "params": {k: round(float(v), 7) for k, v in sorted(shape.params.items())},
            "frames": {k: f.to_json() for k, f in shape.frames.items()}, **extra_meta}
    return write_instance(out_dir, name, manifold_arrays(shape.visual) if visual is None else visual,
                          [manifold_arrays(p) for p in shape.parts], meta)
