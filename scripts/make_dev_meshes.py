"""The real-mesh development set: meshes that no generator of rndf made, for development and
validation only (never the reported figures).

    .venv/bin/python scripts/make_dev_meshes.py [--out data/dev_meshes]

Writes <out>/<category>/<name>.obj (and <name>.frames.json where the frames are known by
construction) for mug, bowl, bottle and container: the artist-made mug and tray that ship with
pybullet_data, and meshes built here the way real assets come: low-poly faceting, open
single-sided surfaces, parts that overlap instead of joining, centimetre units, shapes the
generators do not make (square bottles, foot rings, slatted baskets, round bins). The importer
(`task.<role>.mesh_dir=<out>/<category>`) turns them into instances as it does a user's meshes.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
import trimesh


def revolve(profile, sections: int) -> trimesh.Trimesh:
    """A surface of revolution about z from (radius, z) points, `sections` facets round."""
    return trimesh.creation.revolve(np.asarray(profile, float), sections=sections)


def shell_profile(outer, wall: float, bottom: float):
    """A closed (radius, z) outline of a cup with walls `wall` thick: up the outside, down the inside."""
    outer = np.asarray(outer, float)
    inner = outer[::-1].copy()
    inner[:, 0] = np.maximum(inner[:, 0] - wall, 0.0)
    inner[:, 1] = np.maximum(inner[:, 1], bottom)
    return np.concatenate([[[0.0, 0.0]], outer, inner, [[0.0, bottom]]])


def bar(a, b, size: float) -> trimesh.Trimesh:
    """A square bar of side `size` from point a to point b."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    length = np.linalg.norm(b - a)
    box = trimesh.creation.box([size, size, length])
    z = (b - a) / length
    x = np.cross(z, [0, 0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0, 0])
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], 1)
    T[:3, 3] = (a + b) / 2
    return box.apply_transform(T)


def half_torus_handle(centre, major: float, minor: float, direction, n_arc: int = 24, n_tube: int = 12) -> trimesh.Trimesh:
    """A tube of radius `minor` along a half circle of radius `major` about `centre`, in the vertical
    plane through `direction` and bulging along it; its ends are open (they sit inside the cup wall)."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    z = np.array([0.0, 0.0, 1.0])
    n = np.cross(d, z)                                   # the handle plane's normal
    arc = np.linspace(-np.pi / 2, np.pi / 2, n_arc)
    tube = np.linspace(0, 2 * np.pi, n_tube, endpoint=False)
    verts = []
    for a in arc:
        radial = np.cos(a) * d + np.sin(a) * z           # from the centre to the tube's axis
        for t in tube:
            verts.append(np.asarray(centre) + (major + minor * np.cos(t)) * radial + minor * np.sin(t) * n)
    faces = []
    for i in range(n_arc - 1):
        for j in range(n_tube):
            a, b = i * n_tube + j, i * n_tube + (j + 1) % n_tube
            faces += [[a, b, b + n_tube], [a, b + n_tube, a + n_tube]]
    return trimesh.Trimesh(np.asarray(verts), np.asarray(faces), process=True)


def frames(**named) -> dict:
    return {"frames": {k: {"origin": [float(x) for x in o], "axis": [float(x) for x in a]}
                       for k, (o, a) in named.items()}}


def mugs():
    # low-poly, single-sided: an 8-facet cup wall with a disc bottom and a handle of three bars
    # that poke through the wall (the importer solidifies it)
    wall = revolve([[0.0, 0.0], [0.040, 0.0], [0.046, 0.095]], 8)
    handle = [bar([0.0, -0.036, 0.075], [0.0, -0.070, 0.075], 0.008),
              bar([0.0, -0.070, 0.075], [0.0, -0.070, 0.025], 0.008),
              bar([0.0, -0.070, 0.025], [0.0, -0.034, 0.025], 0.008)]
    yield "lowpoly_open_mug", trimesh.util.concatenate([wall, *handle]), frames(
        rim=([0, 0, 0.095], [0, 0, 1]), bottom=([0, 0, 0], [0, 0, -1]), handle=([0, -0.055, 0.05], [1, 0, 0]))
    # wide and low, modelled in centimetres, thick walls, a round handle at +x
    cup = revolve(shell_profile([[5.5, 0.0], [6.0, 6.0]], 0.5, 0.6), 48)
    handle = half_torus_handle([5.6, 0.0, 3.2], 1.8, 0.45, [1, 0, 0])
    yield "wide_low_mug_cm", trimesh.util.concatenate([cup, handle]), frames(
        rim=([0, 0, 6.0], [0, 0, 1]), bottom=([0, 0, 0], [0, 0, -1]), handle=([6.35, 0, 3.2], [0, 1, 0]))
    # tall, straight, a foot ring, the handle high up at +x+y
    d = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    cup = revolve(shell_profile([[0.030, 0.0], [0.030, 0.006], [0.028, 0.008], [0.034, 0.012],
                                 [0.034, 0.125]], 0.003, 0.012), 32)
    handle = half_torus_handle(0.034 * d + [0, 0, 0.090], 0.020, 0.005, d)
    yield "tall_footed_mug", trimesh.util.concatenate([cup, handle]), frames(
        rim=([0, 0, 0.125], [0, 0, 1]), bottom=([0, 0, 0], [0, 0, -1]),
        handle=(0.0415 * d + [0, 0, 0.090], np.cross([0, 0, 1.0], d)))


def bowls():
    # low-poly, single-sided, round: a 10-facet spherical cap
    a = np.linspace(0, np.pi / 2 * 0.9, 7)
    yield "lowpoly_open_bowl", revolve(np.stack([0.07 * np.sin(a), 0.07 * (1 - np.cos(a))], 1), 10), frames(
        rim=([0, 0, 0.07 * (1 - np.cos(a[-1]))], [0, 0, 1]), bottom=([0, 0, 0], [0, 0, -1]))
    # a foot ring under a flared bowl, thick walls
    yield "footed_bowl", revolve(shell_profile([[0.030, 0.0], [0.032, 0.008], [0.045, 0.014], [0.080, 0.055]],
                                               0.005, 0.014), 48), frames(
        rim=([0, 0, 0.055], [0, 0, 1]), bottom=([0, 0, 0], [0, 0, -1]))
    # straight-walled with a flat bottom, in centimetres
    yield "straight_bowl_cm", revolve(shell_profile([[6.0, 0.0], [6.5, 5.0]], 0.4, 0.5), 40), frames(
        rim=([0, 0, 5.0], [0, 0, 1]), bottom=([0, 0, 0], [0, 0, -1]))


def bottles():
    # a square body with a round neck, overlapping parts
    body = trimesh.creation.box([0.06, 0.06, 0.14]).apply_translation([0, 0, 0.07])
    neck = trimesh.creation.cylinder(0.013, 0.06, sections=24).apply_translation([0, 0, 0.165])
    yield "square_bottle", trimesh.util.concatenate([body, neck]), frames(
        top=([0, 0, 0.195], [0, 0, 1]), bottom=([0, 0, 0], [0, 0, -1]))
    # low-poly, six facets round
    yield "lowpoly_bottle", revolve([[0.0, 0.0], [0.035, 0.0], [0.035, 0.12], [0.012, 0.16], [0.012, 0.20],
                                     [0.0, 0.20]], 6), frames(top=([0, 0, 0.20], [0, 0, 1]), bottom=([0, 0, 0], [0, 0, -1]))
    # tall and thin with a recessed bottom (a punt), in centimetres
    yield "wine_bottle_cm", revolve([[0.0, 1.5], [2.5, 0.3], [3.6, 0.0], [3.7, 20.0], [1.4, 25.0], [1.3, 30.0],
                                     [0.0, 30.0]], 32), frames(top=([0, 0, 30.0], [0, 0, 1]), bottom=([0, 0, 0], [0, 0, -1]))


def containers(pybullet_data: Path):
    # a basket of slats with gaps between them, on a solid floor
    floor = trimesh.creation.box([0.24, 0.18, 0.01]).apply_translation([0, 0, 0.005])
    slats = []
    for z in (0.025, 0.055, 0.085):
        for sx, sy, length, along in ((0.115, 0, 0.18, "y"), (-0.115, 0, 0.18, "y"),
                                      (0, 0.085, 0.24, "x"), (0, -0.085, 0.24, "x")):
            size = [0.01, length, 0.018] if along == "y" else [length, 0.01, 0.018]
            slats.append(trimesh.creation.box(size).apply_translation([sx, sy, z]))
    posts = [trimesh.creation.box([0.012, 0.012, 0.095]).apply_translation([sx, sy, 0.0475])
             for sx in (-0.115, 0.115) for sy in (-0.085, 0.085)]
    yield "slatted_basket", trimesh.util.concatenate([floor, *slats, *posts]), frames(floor=([0, 0, 0.01], [0, 0, 1]))
    # a round bin
    yield "round_bin", revolve(shell_profile([[0.09, 0.0], [0.10, 0.10]], 0.004, 0.006), 48), frames(
        floor=([0, 0, 0.006], [0, 0, 1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("data/dev_meshes"))
    args = ap.parse_args()
    import pybullet_data

    pb = Path(pybullet_data.getDataPath())
    made = {"mug": list(mugs()), "bowl": list(bowls()), "bottle": list(bottles()), "container": list(containers(pb))}
    for category, items in made.items():
        d = args.out / category
        if d.exists():
            shutil.rmtree(d)
        d.mkdir(parents=True)
        for name, mesh, fr in items:
            mesh.export(d / f"{name}.obj")
            (d / f"{name}.frames.json").write_text(json.dumps(fr, indent=1) + "\n")
    # pybullet_data's artist-made mug (z up, handle at +y): its frames are the importer's heuristics
    shutil.copy(pb / "objects" / "mug.obj", args.out / "mug" / "pybullet_mug.obj")
    for category in made:
        print(category, sorted(p.stem for p in (args.out / category).glob("*.obj")))


if __name__ == "__main__":
    main()
