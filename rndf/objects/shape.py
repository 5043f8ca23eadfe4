"""A generated object: a watertight visual solid, its convex collision parts, semantic frames."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from manifold3d import Manifold, OpType

from rndf.io import stable_round


@dataclass
class Frame:
    origin: np.ndarray
    axis: np.ndarray

    def to_json(self) -> dict:
        axis = np.asarray(self.axis, float)
        axis = axis / np.linalg.norm(axis)
        return {"origin": stable_round(self.origin, 7).tolist(),
                "axis": stable_round(axis, 7).tolist()}


@dataclass
class Shape:
    """What a generator returns, in the canonical upright frame (z up, base on z = 0), metres."""

    category: str
    visual: Manifold
    parts: list[Manifold]
    frames: dict[str, Frame]
    params: dict = field(default_factory=dict)


def union(solids: list[Manifold]) -> Manifold:
    solids = [s for s in solids if not s.is_empty()]
    return Manifold.batch_boolean(solids, OpType.Add)


def drop_slivers(solid: Manifold, min_volume: float = 1e-9) -> Manifold:
    """Remove zero-volume shells that unions of face-sharing convex pieces can leave behind."""
    pieces = solid.decompose()
    kept = [c for c in pieces if c.volume() > min_volume]
    return solid if len(kept) == len(pieces) else Manifold.compose(kept)


def hull(points) -> Manifold:
    return Manifold.hull_points(np.asarray(points, dtype=np.float64))


def radial_match(fine_segments: int, coarse_segments: int) -> float:
    """Radius factor that gives a coarse polygon the mean radius of a fine one.

    Both are inscribed in the same circle; without this, thin revolved walls modelled with fewer
    collision segments sit visibly inside the visual wall.
    """
    return (1 + np.cos(np.pi / fine_segments)) / (1 + np.cos(np.pi / coarse_segments))


def revolve_cell_parts(cell_rz: np.ndarray, n_sectors: int, radial_scale: float = 1.0
                       ) -> list[Manifold]:
    """Sweep a convex (r, z) polygon around the z axis as `n_sectors` convex wedges.

    The swept faces between two sector angles are planar (segments rotated about an axis stay
    parallel), so each hull is exactly that sector of the solid of revolution.
    """
    cell_rz = np.asarray(cell_rz, float) * [radial_scale, 1.0]
    parts = []
    angles = np.linspace(0.0, 2 * np.pi, n_sectors + 1)
    for a0, a1 in zip(angles[:-1], angles[1:]):
        pts = []
        for a in (a0, a1):
            c, s = np.cos(a), np.sin(a)
            pts.extend([(r * c, r * s, z) for r, z in cell_rz])
        parts.append(hull(pts))
    return parts


def frustum(z0: float, z1: float, r0: float, r1: float, segments: int) -> Manifold:
    """A convex frustum along z (a cylinder when r0 == r1)."""
    return Manifold.cylinder(z1 - z0, r0, r1, segments).translate((0.0, 0.0, z0))


def tube_along_curve(centres: np.ndarray, radius: float, segments: int = 12) -> list[Manifold]:
    """Convex pieces of a round tube following a polyline: hulls of consecutive cross-sections."""
    centres = np.asarray(centres, float)
    tangents = np.gradient(centres, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    rings = []
    for c, t in zip(centres, tangents):
        ref = np.array([0.0, 1.0, 0.0]) if abs(t[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
        u = np.cross(t, ref)
        u /= np.linalg.norm(u)
        v = np.cross(t, u)
        ang = np.linspace(0, 2 * np.pi, segments, endpoint=False)
        rings.append(c + radius * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v))
    return [hull(np.vstack([a, b])) for a, b in zip(rings[:-1], rings[1:])]
