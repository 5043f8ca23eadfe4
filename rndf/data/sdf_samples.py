"""Stage 2, sdf: M signed-distance samples per instance, in its unit-box normalised frame."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from rndf.io import atomic_dir, ensure_dir, rng_for, sha256_file, sha256_tree, write_json, write_npz
from rndf.objects.instance import list_instances
from rndf.objects.meshio import load_mesh
from rndf.sdf import sample_sdf


def make_sdf_samples(category: str, objects_dir: str | Path, out_dir: str | Path, n_points: int,
                     near_fraction: float, near_sigmas: Sequence[float], seed: int) -> dict:
    """Write `out_dir/<category>/<instance>.npz` (points, sdf, centre, scale) and a manifest.

    A shape point x_n maps to canonical metres as x = x_n / scale + centre, and sdf likewise.
    """
    instances = list_instances(Path(objects_dir) / category)
    ensure_dir(out_dir)
    with atomic_dir(Path(out_dir) / category) as tmp:
        for inst in instances:
            mesh = load_mesh(inst.visual_path)
            samples = sample_sdf(mesh.vertices, mesh.faces, n_points, near_fraction, tuple(near_sigmas),
                                 rng_for(seed, "sdf", category, inst.name))
            write_npz(tmp / f"{inst.name}.npz", samples)
        manifest = {
            "category": category, "n_instances": len(instances), "n_points": n_points,
            "near_fraction": near_fraction, "near_sigmas": list(near_sigmas), "seed": seed,
            "objects_manifest_sha256": sha256_file(Path(objects_dir) / category / "manifest.json"),
            "content_sha256": sha256_tree(tmp),
        }
        write_json(tmp / "manifest.json", manifest)
    return manifest
