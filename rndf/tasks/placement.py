"""Where the settled child is on the parent: the geometric part of the success check.

Contact, upright and the flip test say that the parent holds the child, not that it holds it the
way the task means: a mug resting on a rack's base plate or on top of its pole touches only the
rack and falls off it when the rack is turned over. Each check here looks at the settled poses and
the meshes and says whether the child sits where the task puts it (`success.placement` of
`conf/task/<t>.yaml` names one; a new check is a function registered in `PLACEMENTS`):

- peg_through_handle (hang): the parent's peg segment (base -> tip frame) crosses the plane of the
  child's handle frame at a point outside the child's solid that the child's mesh surrounds in
  that plane (rays in every direction of the plane hit it): the peg passes through the handle's
  opening, wherever the frame origin sits inside it;
- on_one_peg (hang on a rack of several pegs): peg_through_handle on one of the pegs, and the
  child's surface clear of every other peg;
- within_rim (rest on a rim): the child frame's origin lies within the parent's rim radius of the
  parent frame's axis (the radius measured on the parent's mesh at the rim);
- inside (rest inside a container): the child frame's origin, just above the parent's floor, is
  surrounded by the parent's walls (horizontal rays in every direction hit the parent) and has the
  parent's floor just below it.

The frames and the meshes are the instance's own, so the checks hold for imported meshes as they
do for generated ones (`rndf.objects.importer` derives the handle frame from the hole it finds).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Callable

import numpy as np

from rndf.errors import RndfError
from rndf.geometry import transform_points
from rndf.tasks.registry import Registry

if TYPE_CHECKING:
    from rndf.objects.instance import ObjectInstance
    from rndf.tasks.spec import RelationSpec

N_RAYS = 16


@dataclass(frozen=True)
class Placement:
    in_place: bool
    detail: dict          # what the check measured (metres), for the trial record


# check(relation, parent, child, parent_pose, child_pose) -> Placement, poses 4x4 world
PLACEMENTS: Registry[Callable[..., Placement]] = Registry("success.placement")


@lru_cache(maxsize=64)
def _mesh(path: str):
    from rndf.objects.meshio import load_mesh

    m = load_mesh(path)
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)


def _raycaster(inst: ObjectInstance, pose: np.ndarray):
    import open3d as o3d

    v, f = _mesh(str(inst.visual_path))
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(transform_points(pose, v).astype(np.float32)),
                        o3d.core.Tensor(f.astype(np.uint32)))
    return scene


def _hits(scene, origin: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Distance to the first hit along each ray from `origin` (inf where it misses)."""
    import open3d as o3d

    rays = np.concatenate([np.broadcast_to(origin, directions.shape), directions], 1).astype(np.float32)
    return scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().astype(float)


def _inside(scene, point: np.ndarray) -> bool:
    import open3d as o3d

    return bool(scene.compute_occupancy(o3d.core.Tensor(point[None].astype(np.float32))).numpy()[0] > 0.5)


def _plane_directions(normal: np.ndarray, n: int = N_RAYS) -> np.ndarray:
    n_hat = normal / np.linalg.norm(normal)
    u = np.cross(n_hat, [1.0, 0.0, 0.0] if abs(n_hat[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n_hat, u)
    a = 2 * np.pi * np.arange(n) / n
    return np.cos(a)[:, None] * u + np.sin(a)[:, None] * v


def _world_frame(inst: ObjectInstance, name: str, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    origin, axis = inst.frame(name)
    return transform_points(pose, origin[None])[0], pose[:3, :3] @ (axis / np.linalg.norm(axis))


def _size(inst: ObjectInstance) -> float:
    lo, hi = (np.asarray(b, float) for b in inst.meta["bounds"])
    return float(np.linalg.norm(hi - lo))


@PLACEMENTS.register("peg_through_handle")
def peg_through_handle(rel: RelationSpec, parent: ObjectInstance, child: ObjectInstance,
                       parent_pose: np.ndarray, child_pose: np.ndarray) -> Placement:
    if rel.parent_base_frame is None:
        raise RndfError("success.placement=peg_through_handle needs relation.parent_base_frame (the peg's base)")
    a, _ = _world_frame(parent, rel.parent_base_frame, parent_pose)
    b, _ = _world_frame(parent, rel.parent_frame, parent_pose)
    o, n = _world_frame(child, rel.child_frame, child_pose)
    s = float(np.clip((o - a).dot(b - a) / (b - a).dot(b - a), 0.0, 1.0))
    near = {"handle_to_peg_m": float(np.linalg.norm(a + s * (b - a) - o))}   # handle origin to the peg segment
    denom = float(n.dot(b - a))
    t = float(n.dot(o - a)) / denom if abs(denom) > 1e-9 else np.inf
    if not 0.0 <= t <= 1.0:
        return Placement(False, {"peg_crosses_handle_plane": False, **near})
    q = a + t * (b - a)
    scene = _raycaster(child, child_pose)
    reach = _hits(scene, q, _plane_directions(n))
    enclosed = bool(np.all(reach <= _size(child)))
    outside = not _inside(scene, q)
    return Placement(enclosed and outside, {"peg_crosses_handle_plane": True, "peg_along": t, **near,
                                            "peg_to_handle_origin_m": float(np.linalg.norm(q - o)),
                                            "handle_encloses_peg": enclosed, "peg_outside_child": outside})


def peg_frames(rel: RelationSpec, parent: ObjectInstance) -> list[tuple[str, str]]:
    """(base, tip) frame names of each of the parent's pegs: the relation's, then those with the
    suffix _1, _2, ... that the instance has (a rack with several pegs, `make_rack` with n_pegs)."""
    pegs, k = [(rel.parent_base_frame, rel.parent_frame)], 1
    while f"{rel.parent_frame}_{k}" in parent.frames and f"{rel.parent_base_frame}_{k}" in parent.frames:
        pegs.append((f"{rel.parent_base_frame}_{k}", f"{rel.parent_frame}_{k}"))
        k += 1
    return pegs


def _peg_clearance(parent: ObjectInstance, child: ObjectInstance, parent_pose: np.ndarray,
                   child_pose: np.ndarray, base: str, tip: str, n: int = 64) -> float:
    """The gap (metres) between the child's surface and a peg: the child mesh's distance to points
    along the peg's axis, less the peg's radius (negative: the child cuts into the peg)."""
    import open3d as o3d

    if "peg_radius" not in parent.meta.get("params", {}):
        raise RndfError(f"{parent.name}: no params.peg_radius in its metadata; the peg clearance needs it "
                        "(a generated rack has it)")
    a, _ = _world_frame(parent, base, parent_pose)
    b, _ = _world_frame(parent, tip, parent_pose)
    axis = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    scene = _raycaster(child, child_pose)
    d = scene.compute_distance(o3d.core.Tensor(axis.astype(np.float32))).numpy().astype(float)
    return float(d.min() - float(parent.meta["params"]["peg_radius"]))


@PLACEMENTS.register("on_one_peg")
def on_one_peg(rel: RelationSpec, parent: ObjectInstance, child: ObjectInstance, parent_pose: np.ndarray,
               child_pose: np.ndarray, touch_margin: float = 0.001) -> Placement:
    """peg_through_handle on any of the parent's pegs (`peg_frames`), and the child clear of every
    other peg by `touch_margin`: hung on one peg, touching none of the others."""
    from dataclasses import replace

    pegs = peg_frames(rel, parent)
    hung = [peg_through_handle(replace(rel, parent_base_frame=b, parent_frame=t), parent, child,
                               parent_pose, child_pose) for b, t in pegs]
    on = [k for k, h in enumerate(hung) if h.in_place]
    # the gaps to the other pegs, where the mug hangs on one (a rack of one peg, an imported one: none)
    gaps = {k: _peg_clearance(parent, child, parent_pose, child_pose, *pegs[k]) for k in range(len(pegs))
            if on and k != on[0]}
    touching = sorted(k for k, g in gaps.items() if g < touch_margin)
    detail = {"n_pegs": len(pegs), "pegs_through_handle": on, "peg": on[0] if on else None,
              "other_pegs_touched": touching, "other_peg_gap_m": min(gaps.values()) if gaps else None}
    detail.update(hung[on[0] if on else 0].detail)    # the hanging peg's measures, else the demos' peg's
    return Placement(len(on) == 1 and not touching, detail)


def rim_radius(inst: ObjectInstance, frame: str, band: float = 0.01) -> float:
    """The parent's outer radius at its rim: over the mesh's vertices within `band` below the frame
    (along its axis), the largest distance from the axis in each 10-degree sector, median over the
    sectors (a handle that reaches the rim fills few sectors)."""
    v, _ = _mesh(str(inst.visual_path))
    origin, axis = inst.frame(frame)
    axis = axis / np.linalg.norm(axis)
    d = v - origin
    h = d @ axis
    ring = d[(h <= 1e-6) & (h >= -band)]
    if len(ring) < 3:
        raise RndfError(f"{inst.name}: no mesh within {band} m below its {frame} frame; is the frame on the rim?")
    radial = ring - np.outer(ring @ axis, axis)
    r = np.linalg.norm(radial, axis=1)
    u = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    ang = np.arctan2(radial @ np.cross(axis, u), radial @ u)
    sector = ((ang + np.pi) // np.deg2rad(10)).astype(int)
    return float(np.median([r[sector == s].max() for s in np.unique(sector)]))


@PLACEMENTS.register("within_rim")
def within_rim(rel: RelationSpec, parent: ObjectInstance, child: ObjectInstance,
               parent_pose: np.ndarray, child_pose: np.ndarray) -> Placement:
    o, axis = _world_frame(parent, rel.parent_frame, parent_pose)
    p, _ = _world_frame(child, rel.child_frame, child_pose)
    v = p - o
    off = float(np.linalg.norm(v - v.dot(axis) * axis))
    radius = rim_radius(parent, rel.parent_frame)
    return Placement(off <= radius, {"child_off_axis_m": off, "rim_radius_m": radius})


@PLACEMENTS.register("inside")
def inside(rel: RelationSpec, parent: ObjectInstance, child: ObjectInstance, parent_pose: np.ndarray,
           child_pose: np.ndarray, lift: float = 0.005, floor_gap: float = 0.02) -> Placement:
    o, up = _world_frame(parent, rel.parent_frame, parent_pose)
    p, _ = _world_frame(child, rel.child_frame, child_pose)
    height = float((p - o).dot(up))
    probe = p + (lift - min(height, 0.0)) * up     # never below the floor plane
    scene = _raycaster(parent, parent_pose)
    walls = _hits(scene, probe, _plane_directions(up))
    floor = float(_hits(scene, probe, -up[None])[0])
    surrounded = bool(np.all(walls <= _size(parent)))
    on_floor = floor <= lift + floor_gap and height <= floor_gap
    return Placement(surrounded and on_floor, {"walls_surround_child": surrounded,
                                               "height_above_floor_m": height,
                                               "floor_below_m": floor if np.isfinite(floor) else None})


def check_placement(name: str, rel: RelationSpec, parent: ObjectInstance, child: ObjectInstance,
                    parent_pose: np.ndarray, child_pose: np.ndarray) -> Placement:
    return PLACEMENTS[name](rel, parent, child, np.asarray(parent_pose, float), np.asarray(child_pose, float))
