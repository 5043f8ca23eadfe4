"""A category's instance set on disk: generated procedurally or imported from user meshes."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

from rndf.errors import ConfigError
from rndf.io import atomic_dir, ensure_dir, rng_for, sha256_tree, write_json
from rndf.objects.generators import GENERATORS, generate
from rndf.objects.instance import write_shape
from rndf.objects.splits import SPLITS, split_of


def check_category(category: str) -> str:
    if category not in GENERATORS:
        raise ConfigError(f"unknown category '{category}'; choose one of {', '.join(GENERATORS)}")
    return category


def write_manifest(cat_dir: Path, category: str, source: dict, names: dict[str, list[str]]) -> dict:
    manifest = {"category": category, "source": source, "counts": {k: len(v) for k, v in names.items()},
                "splits": names, "content_sha256": sha256_tree(cat_dir, exclude=("manifest.json",))}
    write_json(cat_dir / "manifest.json", manifest)
    return manifest


def make_procedural(category: str, ranges: Mapping, out_dir: str | Path, counts: Mapping[str, int],
                    seed: int, visual_segments: int = 48, collision_segments: int = 16,
                    corruption: Mapping | None = None, widened: Mapping | None = None,
                    widened_splits: Sequence[str] = ()) -> dict:
    """Generate `counts` (split -> number: train, val, test) instances into `out_dir/<category>/`,
    replacing it as a whole: the first are train, then val, then test.

    Instance i depends only on (seed, category, i): growing the last split keeps earlier instances.
    `widened` (conf/category/<c>.yaml `widened`): ranges that replace those of `ranges` for the
    instances of `widened_splits`; the draws are the same, so a split left out gets the shapes of
    `ranges` alone.
    `corruption` ({fraction, splits, kinds, shell}, conf/config.yaml `objects.corruption`): that
    fraction of the instances of those splits get one of the kinds' defects in their visual mesh,
    repaired as the importer repairs (`rndf.objects.corrupt`); their collision parts stay clean.
    The draw has its own random stream, so the shapes are those of an uncorrupted run.
    """
    check_category(category)
    ensure_dir(out_dir)
    counts = {s: int(counts.get(s, 0)) for s in SPLITS}
    names: dict[str, list[str]] = {s: [] for s in SPLITS}
    with atomic_dir(Path(out_dir) / category) as tmp:
        for i in range(sum(counts.values())):
            split = split_of(i, counts)
            name = f"{category}_{i:04d}"
            own = {**ranges, **(widened or {})} if split in widened_splits else ranges
            shape = generate(category, own, rng_for(seed, category, i), visual_segments, collision_segments)
            meta = {"split": split, "source": "procedural", "seed": seed, "index": i}
            defect = _corruption_of(corruption, split, rng_for(seed, category, i, "corrupt"))
            write_shape(tmp, name, shape, meta, visual=None if defect is None else
                        _corrupted(shape, defect, corruption, meta))
            names[split].append(name)
        source = {"kind": "procedural", "seed": seed, "ranges": {k: list(v) for k, v in ranges.items()},
                  "visual_segments": visual_segments, "collision_segments": collision_segments}
        if widened and any(counts[s] for s in widened_splits):
            source["widened"] = {"splits": [s for s in SPLITS if s in widened_splits],
                                 "ranges": {k: list(v) for k, v in widened.items()}}
        if corruption and float(corruption["fraction"]) > 0:
            source["corruption"] = dict(corruption)
        manifest = write_manifest(tmp, category, source, names)
    return manifest


def _corruption_of(corruption: Mapping | None, split: str, rng) -> tuple[str, object] | None:
    """(kind, rng) for an instance that gets a defect, else None."""
    if not corruption or float(corruption["fraction"]) <= 0 or split not in corruption["splits"]:
        return None
    if rng.uniform() >= float(corruption["fraction"]):
        return None
    kinds = list(corruption["kinds"])
    return kinds[int(rng.integers(len(kinds)))], rng


def _corrupted(shape, defect, corruption: Mapping, meta: dict):
    from rndf.objects.corrupt import corrupt_visual
    from rndf.objects.meshio import manifold_arrays

    kind, rng = defect
    v, f, info = corrupt_visual(*manifold_arrays(shape.visual), kind, rng, float(corruption["shell"]))
    meta["corruption"] = {k: (round(float(x), 7) if isinstance(x, float) else x) for k, x in info.items()}
    return v, f
