"""Procedural generators for the five categories.

Each generator draws its parameters from `ranges` (a mapping name -> [low, high], from
`conf/category/<name>.yaml`) and returns a `Shape`: the visual solid is a boolean union of solids
(manifold3d), the collision parts are convex pieces whose union is that solid up to the coarser
angular resolution of revolved surfaces.
"""

from __future__ import annotations

from typing import Callable, Mapping

import numpy as np

from rndf.errors import ConfigError
from rndf.objects.shape import (Frame, Shape, drop_slivers, frustum, hull, radial_match,
                                revolve_cell_parts, tube_along_curve, union)
from manifold3d import CrossSection, Manifold


class ParamDraw:
    """Draws named parameters uniformly from their configured ranges and records them."""

    def __init__(self, ranges: Mapping, rng: np.random.Generator, category: str):
        self.ranges, self.rng, self.category, self.values = ranges, rng, category, {}

    def __call__(self, name: str, index: int | None = None) -> float:
        """A value of range `name`; `index` draws another of the same range (recorded as name_index)."""
        lo, hi = self._range(name)
        value = float(self.rng.uniform(lo, hi))
        self.values[name if index is None else f"{name}_{index}"] = value
        return value

    def integer(self, name: str) -> int:
        """An integer drawn uniformly from the range [low, high], both included."""
        lo, hi = self._range(name)
        if lo != int(lo) or hi != int(hi):
            raise ConfigError(f"category {self.category}: range '{name}' must have integer ends, not [{lo}, {hi}]")
        value = int(self.rng.integers(int(lo), int(hi) + 1))
        self.values[name] = value
        return value

    def _range(self, name: str) -> tuple[float, float]:
        if name not in self.ranges:
            raise ConfigError(f"category {self.category}: generator range '{name}' missing from config")
        lo, hi = (float(v) for v in self.ranges[name])
        if hi < lo:
            raise ConfigError(f"category {self.category}: range '{name}' has low {lo} > high {hi}")
        return lo, hi


def _revolve(profile_rz, segments: int) -> Manifold:
    return Manifold.revolve(CrossSection([np.asarray(profile_rz, float)]), segments)


def make_mug(p: ParamDraw, visual_segments: int, collision_segments: int) -> Shape:
    h = p("height")
    r_top = p("radius_top")
    r_bot = r_top * p("bottom_ratio")
    t = p("wall")
    tb = p("bottom")
    a_x = p("handle_reach")        # centre-line ellipse semi-axis, outward from the wall
    a_z = p("handle_half_height")  # centre-line ellipse semi-axis, vertical
    r_h = p("handle_radius")       # tube radius
    z_frac = p("handle_height")    # where the handle centre sits, as a fraction of the free span
    # drawn after the ranges above, so that zero-width ranges give the mugs those alone give
    squareness = p("handle_squareness")   # superellipse exponent of the centre line: 2 = ellipse
    recess = p("base_recess")              # depth of the underside's recess inside a foot ring
    foot = p("foot_width")                 # radial width of that foot ring

    def r_out(z):
        return r_bot + (r_top - r_bot) * z / h

    recess = min(recess, tb - 0.002)
    if recess > 1e-4 and foot > 1e-4:      # a foot ring: the underside recessed inside it
        r_in = max(r_bot - foot, 0.004)
        body_profile = [(0, recess), (r_in, recess), (r_in, 0), (r_bot, 0), (r_top, h), (r_top - t, h),
                        (r_out(tb) - t, tb), (0, tb)]
    else:
        recess = 0.0
        body_profile = [(0, 0), (r_bot, 0), (r_top, h), (r_top - t, h), (r_out(tb) - t, tb), (0, tb)]
    cavity = [(0, tb), (r_out(tb) - t, tb), (r_out(h + 0.01) - t, h + 0.01), (0, h + 0.01)]
    # the arc ends where the centre line reaches the middle of the wall
    end = np.pi / 2 + np.arcsin(min(t / (2 * a_x), 0.9))
    theta = np.linspace(-end, end, 13)

    def superellipse(u):   # |cos|^(2/n), |sin|^(2/n) with signs: n = 2 an ellipse, larger squarer
        return np.sign(u) * np.abs(u) ** (2.0 / squareness)

    def handle_line(a_z: float) -> tuple[np.ndarray, float]:
        lo, hi = a_z + r_h + 0.003, h - a_z - r_h - 0.003
        z_c = lo + z_frac * max(hi - lo, 0.0)
        return np.stack([r_out(z_c) + a_x * superellipse(np.cos(theta)), np.zeros_like(theta),
                         z_c + a_z * superellipse(np.sin(theta))], 1), z_c

    def to_wall(line: np.ndarray) -> np.ndarray:
        ends = [np.array([r_out(z) - t / 2, 0.0, z]) for z in (line[0, 2], line[-1, 2])]
        return np.vstack([ends[0], line, ends[1]])

    centre_line, z_c = handle_line(a_z)
    x_c = r_out(z_c)
    handle = tube_along_curve(centre_line, r_h)
    body, hollow = _revolve(body_profile, visual_segments), _revolve(cavity, visual_segments)
    visual = union([body, *handle]) - hollow
    if drop_slivers(visual).genus() < 1:
        # a wall that narrows downwards (bottom_ratio < 1) can leave the lower end's flat face
        # short of the wall, so the handle is a hook, not a loop: carry each end on to the middle
        # of the wall at its own height (mugs whose handle already closes are left as they were)
        centre_line = to_wall(centre_line)
        handle = tube_along_curve(centre_line, r_h)
        visual = union([body, *handle]) - hollow
    if drop_slivers(visual).genus() < 1:
        # a handle taller than a low cup has its upper end above the rim, where there is no wall:
        # shorten it to end 2 mm below the rim
        a_z = max((h - r_h - 0.005) / 2 - 0.001, r_h + 0.004)
        centre_line, z_c = handle_line(a_z)
        x_c = r_out(z_c)
        centre_line = to_wall(centre_line)
        handle = tube_along_curve(centre_line, r_h)
        visual = union([body, *handle]) - hollow
    k = radial_match(visual_segments, collision_segments)
    wall_cell = [(r_out(tb) - t, tb), (r_out(tb), tb), (r_top, h), (r_top - t, h)]
    if recess > 0:      # the foot ring, then the bottom above the recess
        ring = [(r_in, 0.0), (r_bot, 0.0), (r_out(recess), recess), (r_in, recess)]
        base = [*revolve_cell_parts(ring, collision_segments, k),
                frustum(recess, tb, k * r_out(recess), k * r_out(tb), collision_segments)]
    else:
        base = [frustum(0.0, tb, k * r_bot, k * r_out(tb), collision_segments)]
    parts = [*base, *revolve_cell_parts(wall_cell, collision_segments, k), *handle]
    hole_x = x_c + (a_x - r_h) / 2
    frames = {
        "handle": Frame(np.array([hole_x, 0.0, z_c]), np.array([0.0, 1.0, 0.0])),
        "rim": Frame(np.array([0.0, 0.0, h]), np.array([0.0, 0.0, 1.0])),
        "bottom": Frame(np.zeros(3), np.array([0.0, 0.0, -1.0])),
    }
    derived = {"handle_hole_width": a_x - r_h, "handle_hole_height": 2 * (a_z - r_h), "handle_z": z_c,
               "base_recess_used": recess}
    return Shape("mug", visual, parts, frames, {**p.values, **derived})


def make_bowl(p: ParamDraw, visual_segments: int, collision_segments: int) -> Shape:
    R = p("radius")
    h = R * p("depth_ratio")
    r_foot = R * p("foot_ratio")
    t = p("wall")
    k_curve = p("curvature")
    # drawn after the ranges above, so that zero-width ranges give the bowls those alone give
    foot_h = p("foot_height")     # a foot ring this tall under the bowl (0: the bowl stands on its base)
    n_levels = 6

    zs = h * np.linspace(0.0, 1.0, n_levels + 1) ** 1.5   # denser near the bottom, where it bends
    outer = np.stack([r_foot + (R - r_foot) * (zs / h) ** k_curve, zs], 1)
    # the inner surface is the outer one offset by t along its normal (constant wall thickness)
    tangent = np.gradient(outer, axis=0)
    tangent[0] = (1.0, 0.0)   # r(z) has a horizontal tangent at the foot for curvature < 1
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    inner = outer + t * np.stack([-tangent[:, 1], tangent[:, 0]], 1)
    inner[-1] = (outer[-1, 0] - t / tangent[-1, 1], h)    # a level rim at z = h
    profile = [(0, 0), *outer, *inner[::-1], (0, inner[0, 1])]
    k = radial_match(visual_segments, collision_segments)
    if foot_h > 1e-4:
        # the bowl raised onto a ring at its foot: the underside inside the ring stays open
        ring_in = max(r_foot - max(t, 0.003), 0.004)
        profile = [(0, foot_h), (ring_in, foot_h), (ring_in, 0), (r_foot, 0),
                   *[(r, z + foot_h) for r, z in outer], *[(r, z + foot_h) for r, z in inner[::-1]],
                   (0, inner[0, 1] + foot_h)]
        outer, inner = outer + [0, foot_h], inner + [0, foot_h]
    visual = _revolve(profile, visual_segments)
    if foot_h > 1e-4:
        ring = [(ring_in, 0.0), (r_foot, 0.0), (r_foot, foot_h), (ring_in, foot_h)]
        parts = [*revolve_cell_parts(ring, collision_segments, k),
                 frustum(foot_h, inner[0, 1], k * r_foot, k * inner[0, 0], collision_segments)]
    else:
        parts = [frustum(0.0, inner[0, 1], k * r_foot, k * inner[0, 0], collision_segments)]
    for j in range(n_levels):
        cell = [inner[j], outer[j], outer[j + 1], inner[j + 1]]
        parts.extend(revolve_cell_parts(cell, collision_segments, k))
    top = h + foot_h if foot_h > 1e-4 else h
    frames = {"rim": Frame(np.array([0.0, 0.0, top]), np.array([0.0, 0.0, 1.0])),
              "bottom": Frame(np.zeros(3), np.array([0.0, 0.0, -1.0]))}
    return Shape("bowl", visual, parts, frames, {**p.values, "height": top})


def make_bottle(p: ParamDraw, visual_segments: int, collision_segments: int) -> Shape:
    r_b = p("radius")
    h_b = p("body_height")
    h_s = p("shoulder_height")
    r_n = r_b * p("neck_ratio")
    h_n = p("neck_height")
    lip = p("lip")
    # drawn after the ranges above, so that zero-width ranges give the bottles those alone give
    punt = p("punt")              # depth of the recess in the base (a wine bottle's punt)
    cap_h = p("cap_height")       # a screw cap this tall over the neck (0: none)
    # a rounded shoulder: radius follows a quarter cosine from the body to the neck
    s = np.linspace(0.0, 1.0, 5)
    shoulder = [(r_n + (r_b - r_n) * np.cos(np.pi / 2 * u), h_b + h_s * u) for u in s]
    z_neck = h_b + h_s
    z_top = z_neck + h_n
    base = [(0, 0), (r_b, 0)]
    if punt > 1e-4:   # the base recessed inside a rim of 15 % of the radius
        base = [(0, punt), (0.85 * r_b, 0), (r_b, 0)]
    top = [(r_n, z_top - 0.004), (r_n + lip, z_top - 0.004), (r_n + lip, z_top), (0, z_top)]
    if cap_h > 1e-4:  # a cap over the top of the neck, wider than the lip
        r_cap = r_n + lip + 0.0015
        top = [(r_n, z_top - cap_h), (r_cap, z_top - cap_h), (r_cap, z_top + 0.002), (0, z_top + 0.002)]
        z_top += 0.002
    profile = [*base, *shoulder, *top]
    visual = _revolve(profile, visual_segments)
    k = radial_match(visual_segments, collision_segments)
    parts = [frustum(0.0, h_b, k * r_b, k * r_b, collision_segments)]
    for (ra, za), (rb_, zb) in zip(shoulder[:-1], shoulder[1:]):
        parts.append(frustum(za, zb, k * ra, k * rb_, collision_segments))
    if cap_h > 1e-4:
        z_cap = z_top - 0.002 - cap_h
        parts.append(frustum(z_neck, z_cap, k * r_n, k * r_n, collision_segments))
        parts.append(frustum(z_cap, z_top, k * r_cap, k * r_cap, collision_segments))
    else:
        parts.append(frustum(z_neck, z_top - 0.004, k * r_n, k * r_n, collision_segments))
        parts.append(frustum(z_top - 0.004, z_top, k * (r_n + lip), k * (r_n + lip), collision_segments))
    frames = {"top": Frame(np.array([0.0, 0.0, z_top]), np.array([0.0, 0.0, 1.0])),
              "bottom": Frame(np.zeros(3), np.array([0.0, 0.0, -1.0]))}
    return Shape("bottle", visual, parts, frames, {**p.values, "height": z_top})


def make_rack(p: ParamDraw, visual_segments: int, collision_segments: int) -> Shape:
    """A pole on a round base with one peg, or, where the ranges have `n_pegs`, that many pegs
    spread evenly around the pole (each `peg_azimuth_jitter_deg` off its share, at its own
    `peg_height`): the frames of peg k > 0 are peg_base_k and peg_tip_k."""
    r_base = p("base_radius")
    t_base = p("base_thickness")
    r_pole = p("pole_radius")
    L = p("pole_length")
    r_peg = p("peg_radius")
    L_peg = p("peg_length")
    tilt = np.deg2rad(p("peg_tilt_deg"))
    heights = [p("peg_height")]
    azimuths = [0.0]
    n_pegs = p.integer("n_pegs") if "n_pegs" in p.ranges else 1
    for k in range(1, n_pegs):
        azimuths.append(2 * np.pi * k / n_pegs + np.deg2rad(p("peg_azimuth_jitter_deg", k)))
        heights.append(p("peg_height", k))

    base = frustum(0.0, t_base, r_base, r_base, visual_segments)
    pole = frustum(t_base - 1e-4, t_base + L, r_pole, r_pole, visual_segments)
    pegs, frames = [], {}
    for k, (az, h) in enumerate(zip(azimuths, heights)):
        d = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
        root = np.array([0.0, 0.0, t_base + L * h])
        base_pt = root + d * (r_pole / np.sin(tilt))  # where the peg's axis leaves the pole surface
        tip = base_pt + d * L_peg
        pegs += tube_along_curve(np.stack([root, tip]), r_peg, segments=max(12, visual_segments // 3))
        suffix = "" if k == 0 else f"_{k}"
        frames[f"peg_base{suffix}"], frames[f"peg_tip{suffix}"] = Frame(base_pt, d), Frame(tip, d)
    visual = union([base, pole, *pegs])
    k = radial_match(visual_segments, collision_segments)
    parts = [frustum(0.0, t_base, k * r_base, k * r_base, collision_segments),
             frustum(t_base - 1e-4, t_base + L, k * r_pole, k * r_pole, collision_segments), *pegs]
    return Shape(p.category, visual, parts, frames, p.values)


def make_container(p: ParamDraw, visual_segments: int, collision_segments: int) -> Shape:
    X = p("length")
    Y = p("width")
    H = p("wall_height")
    t = p("wall")
    tf = p("floor")
    lean = np.tan(np.deg2rad(p("wall_tilt_deg")))
    # drawn after the ranges above, so that a zero-width range gives the boxes those alone give
    if p("round") >= 0.5:      # a round (elliptic) bin instead of a box
        return _round_bin(p, X, Y, H, t, tf, lean, visual_segments, collision_segments)

    def wall(axis: int, sign: float) -> Manifold:
        half = (X / 2, Y / 2)
        other = 1 - axis
        pts = []
        for z in (0.0, H):
            out = half[axis] + z * lean
            span = half[other] + z * lean
            for n in (out - t, out):
                for m in (-span, span):
                    q = [0.0, 0.0, z]
                    q[axis], q[other] = sign * n, m
                    pts.append(q)
        return hull(pts)

    floor = Manifold.cube((X, Y, tf), center=True).translate((0.0, 0.0, tf / 2))
    walls = [wall(a, s) for a in (0, 1) for s in (-1.0, 1.0)]
    parts = [floor, *walls]
    visual = union(parts)
    frames = {"floor": Frame(np.array([0.0, 0.0, tf]), np.array([0.0, 0.0, 1.0]))}
    return Shape("container", visual, parts, frames, p.values)


def _round_bin(p: ParamDraw, X: float, Y: float, H: float, t: float, tf: float, lean: float,
               visual_segments: int, collision_segments: int) -> Shape:
    """An elliptic bin with semi-axes X/2, Y/2 at the floor, walls `t` thick leaning out by `lean`."""
    def ring(n: int, z: float, inset: float, k: float = 1.0) -> np.ndarray:
        a = np.linspace(0, 2 * np.pi, n, endpoint=False)
        rx, ry = k * (X / 2 + z * lean - inset), k * (Y / 2 + z * lean - inset)
        return np.stack([rx * np.cos(a), ry * np.sin(a), np.full(n, z)], 1)

    def pieces(n: int, k: float = 1.0) -> list[Manifold]:
        out = []
        for i in range(n):
            j = [i, (i + 1) % n]
            out.append(hull(np.vstack([ring(n, z, inset, k)[j] for z in (0.0, H) for inset in (0.0, t)])))
        return out
    floor_pts = ring(visual_segments, 0.0, 0.0)
    floor = hull(np.vstack([floor_pts, floor_pts + [0, 0, tf]]))
    # a bin is wider than a cup and its wall as thin: twice the collision segments keep the parts'
    # wall on the visual one; coarser polygons scaled to the same mean radius
    n = 2 * collision_segments
    k = radial_match(visual_segments, n)
    coarse = ring(n, 0.0, 0.0, k)
    parts = [hull(np.vstack([coarse, coarse + [0, 0, tf]])), *pieces(n, k)]
    visual = union([floor, *pieces(visual_segments)])
    frames = {"floor": Frame(np.array([0.0, 0.0, tf]), np.array([0.0, 0.0, 1.0]))}
    return Shape("container", visual, parts, frames, p.values)


GENERATORS: dict[str, Callable[[ParamDraw, int, int], Shape]] = {
    "mug": make_mug, "bowl": make_bowl, "bottle": make_bottle, "rack": make_rack,
    "container": make_container, "multi_rack": make_rack,
}


def generate(category: str, ranges: Mapping, rng: np.random.Generator,
             visual_segments: int = 48, collision_segments: int = 16) -> Shape:
    if category not in GENERATORS:
        raise ConfigError(f"unknown category '{category}'; choose one of {', '.join(GENERATORS)}")
    shape = GENERATORS[category](ParamDraw(ranges, rng, category), visual_segments, collision_segments)
    shape.visual = drop_slivers(shape.visual)
    return shape
