"""Lineage: from a metrics file back to everything that produced it, checked against the disk.

Every artefact records the hashes of what it was made from:

    evaluate metrics.json       provenance.json beside it: inputs {path: sha256} (checkpoints, targets, demos, object manifests)
    train / eval_ndf metrics    the checkpoint next to them (embedded metrics, or checkpoint_sha256)
    NDF checkpoint (.ckpt)      config (data_dir), data_manifest_sha256, git revision; a fine-tuned
                                one also its start (config init_from, metrics init_from_sha256)
    targets (.pt)               meta.inputs {path: sha256} (both checkpoints, the demos)
    relation energy (ebm_*.ckpt) inputs {path: sha256} (both NDF checkpoints, the demos)
    demo (.mcap)                provenance: the parent's and child's objects manifests
    ndf_data manifest.json      every shard's sha256, the objects and SDF manifests
    objects / sdf manifest.json content_sha256 of the directory

`walk(path)` follows these links recursively and returns a tree of `Link`s; each says whether the
file on disk still has the hash its consumer recorded ("matches"), differs ("MISMATCH"), is
absent ("missing": regenerate it, e.g. `dvc repro`), or could not be read ("unreadable"). A file
that `dvc.lock` lists as a stage output is also checked against the md5 recorded there.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from rndf.errors import RndfError
from rndf.io import sha256_file, sha256_tree

OK, MISMATCH, MISSING, UNREADABLE = "matches", "MISMATCH", "missing", "unreadable"


@dataclass
class Link:
    path: str
    kind: str
    status: str = OK               # of this file against what its consumer recorded
    expected: str | None = None    # recorded sha256 (None: the root, or nothing recorded)
    info: dict = field(default_factory=dict)     # git revision, config hash, category ...
    checks: list[tuple[str, str]] = field(default_factory=list)   # (what, status) inside the file
    children: list["Link"] = field(default_factory=list)

    def all_match(self) -> bool:
        return (self.status == OK and all(s == OK for _, s in self.checks)
                and all(c.all_match() for c in self.children))

    def problems(self) -> list[str]:
        out = [] if self.status == OK else [f"{self.path}: {self.status}"]
        out += [f"{self.path}: {what}: {s}" for what, s in self.checks if s != OK]
        for c in self.children:
            out += c.problems()
        return out

    def to_dict(self) -> dict:
        return {"path": self.path, "kind": self.kind, "status": self.status, "expected": self.expected,
                "info": self.info, "checks": self.checks, "children": [c.to_dict() for c in self.children]}


def _kind(path: Path) -> str:
    name = path.name
    if name.startswith("ebm_") and name.endswith(".ckpt"):
        return "energy"
    if name.endswith(".ckpt"):
        return "checkpoint"
    if name.startswith("targets_") and name.endswith(".pt"):
        return "targets"
    if name.endswith(".mcap"):
        return "demo" if name.startswith("demo_") else "rollout"
    if name == "manifest.json":
        return "manifest"
    if name.endswith(".eval.json"):
        return "ndf evaluation"
    if name.endswith(".metrics.json"):
        return "training metrics"
    if name.endswith(".json"):
        return "metrics"
    return "file"


def walk(path: str | Path, expected: str | None = None, root: Path | None = None,
         _seen: dict | None = None) -> Link:
    """The lineage tree of `path`; relative paths recorded in artefacts resolve against `root`
    (default: the current directory, where the stages run)."""
    root = Path(root) if root is not None else Path.cwd()
    seen = _seen if _seen is not None else {}
    p = Path(path)
    full = p if p.is_absolute() else root / p
    link = Link(str(path), _kind(p), expected=expected)
    if not full.is_file():
        link.status = MISSING
        return link
    if expected is not None and sha256_file(full) != expected:
        link.status = MISMATCH
    key = (str(full.resolve()), expected)
    if key in seen:                      # a shared input (the mug NDF of two tasks): walked once
        link.info = {"see": "above"}
        return link
    seen[key] = link
    lock = _dvc_lock(root, seen)
    rel = _relative(full, root)
    if rel in lock:
        link.checks.append((f"dvc.lock ({lock[rel][0]})", OK if _md5(full) == lock[rel][1] else MISMATCH))
    try:
        _READERS.get(link.kind, _plain)(full, link, root, seen)
    except RndfError as exc:
        link.status = UNREADABLE if link.status == OK else link.status
        link.info["error"] = str(exc)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        link.status = UNREADABLE if link.status == OK else link.status
        link.info["error"] = f"{type(exc).__name__}: {exc}"
    return link


def _relative(full: Path, root: Path) -> str:
    try:
        return str(full.resolve().relative_to(root.resolve()))
    except ValueError:
        return str(full)


def _md5(path: Path) -> str:
    import hashlib

    h = hashlib.md5()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _dvc_lock(root: Path, seen: dict) -> dict[str, tuple[str, str]]:
    """{output path: (stage, md5)} of the file outputs in root/dvc.lock (read once per walk)."""
    if "__dvc_lock__" not in seen:
        import yaml

        outs: dict[str, tuple[str, str]] = {}
        lock = root / "dvc.lock"
        if lock.is_file():
            for stage, body in (yaml.safe_load(lock.read_text()) or {}).get("stages", {}).items():
                for out in body.get("outs", []):
                    md5 = out.get("md5", "")
                    if md5 and not md5.endswith(".dir"):
                        outs[str(out["path"])] = (stage, md5)
        seen["__dvc_lock__"] = outs
    return seen["__dvc_lock__"]


def _child(link: Link, path: str, sha: str | None, root: Path, seen: dict) -> None:
    link.children.append(walk(path, sha, root, seen))


def _plain(full: Path, link: Link, root: Path, seen: dict) -> None:
    pass


def _metrics(full: Path, link: Link, root: Path, seen: dict) -> None:
    from rndf.provenance import run_provenance

    data = json.loads(full.read_text())
    prov = run_provenance(full.parent) or data.get("provenance") or {}
    link.info = {k: prov[k] for k in ("stage", "git_rev", "git_dirty", "config_sha256") if k in prov}
    for k in ("task", "pose", "method", "n_trials", "success_rate"):
        if k in data:
            link.info[k] = data[k]
    if not prov.get("inputs"):
        raise RndfError(f"{full} records no inputs (written before lineage was recorded? re-run its stage)")
    for path, sha in sorted(prov["inputs"].items()):
        _child(link, path, sha, root, seen)


def _release_metrics(full: Path, link: Link, root: Path, seen: dict) -> None:
    """`<name>.metrics.json` beside the release `<name>.ckpt` (an NDF, or an `ebm_` energy) that
    embeds the same metrics."""
    from rndf.models.checkpoint import read_checkpoint
    from rndf.models.ebm_train import load_ebm

    ckpt = full.with_name(full.name.replace(".metrics.json", ".ckpt"))
    metrics = json.loads(full.read_text())
    link.info = {"steps": metrics.get("steps"), "train_minutes": metrics.get("train_minutes")}
    sub = walk(str(Path(link.path).with_name(ckpt.name)), None, root, seen)
    link.children.append(sub)
    if sub.status == OK:
        embedded = load_ebm(ckpt)[1] if sub.kind == "energy" else read_checkpoint(ckpt)
        same = embedded.get("metrics") == metrics
        link.checks.append(("the same metrics as embedded in " + ckpt.name, OK if same else MISMATCH))


def _ndf_evaluation(full: Path, link: Link, root: Path, seen: dict) -> None:
    data = json.loads(full.read_text())
    link.info = {"category": data.get("category"),
                 **{f["frame"]: f"median {100 * f['median_m']:.2f} cm" for f in data.get("frames", [])}}
    _child(link, data["checkpoint"], data["checkpoint_sha256"], root, seen)


def _checkpoint(full: Path, link: Link, root: Path, seen: dict) -> None:
    from rndf.models.checkpoint import fine_tuning_start, read_checkpoint
    from rndf.provenance import config_hash

    ck = read_checkpoint(full)
    prov = ck.get("provenance", {})
    link.info = {"category": ck["category"], "git_rev": prov.get("git_rev", "unknown"),
                 "git_dirty": prov.get("git_dirty"), "config_sha256": config_hash(ck["config"]),
                 "steps": ck.get("metrics", {}).get("steps")}
    data_dir = ck["config"].get("data_dir")
    if not data_dir:
        raise RndfError(f"checkpoint {full} does not record its data_dir")
    _child(link, str(Path(data_dir) / "manifest.json"), ck["data_manifest_sha256"], root, seen)
    init_sha = ck.get("metrics", {}).get("init_from_sha256")
    if init_sha and ck["config"].get("init_from"):
        start = str(ck["config"]["init_from"])
        found = fine_tuning_start(ck, root, seen.setdefault("__models_by_sha__", {}))
        if found is not None and _relative(found, root) != _relative(root / start, root):
            # the start file moved (a promoted release kept its start under models/)
            link.checks.append((f"fine-tuning start {start} moved to {_relative(found, root)}", OK))
            start = _relative(found, root)
        _child(link, start, init_sha, root, seen)   # the fine-tuning start


def _targets(full: Path, link: Link, root: Path, seen: dict) -> None:
    from rndf.inference.relation import RelationTargets

    t = RelationTargets.load(full)
    link.info = {"task": t.task, "git_rev": t.meta.get("git_rev", "unknown"),
                 "config_sha256": t.meta.get("config_sha256")}
    inputs = t.meta.get("inputs")
    if not inputs:
        raise RndfError(f"targets {full} record no inputs (built before lineage was recorded? rebuild them)")
    for path, sha in sorted(inputs.items()):
        _child(link, path, sha, root, seen)


def _energy(full: Path, link: Link, root: Path, seen: dict) -> None:
    from rndf.models.ebm_train import load_ebm

    _, meta = load_ebm(full)
    prov = meta.get("provenance", {})
    link.info = {"task": meta["task"], "git_rev": prov.get("git_rev", "unknown"),
                 "steps": meta.get("metrics", {}).get("steps")}
    for path, sha in sorted(meta.get("inputs", {}).items()):
        _child(link, path, sha, root, seen)


def _mcap(full: Path, link: Link, root: Path, seen: dict) -> None:
    from rndf.recording.foxglove import read_mcap

    mc = read_mcap(full)
    prov = mc.metadata.get("provenance", {})
    link.info = {k: prov[k] for k in ("git_rev", "config_sha256", "seed") if k in prov}
    if link.kind == "demo":
        d = mc.metadata.get("demo", {})
        link.info["task"] = d.get("task")
        for role in ("parent", "child"):
            mesh = d.get(f"{role}_mesh")
            if mesh and f"{role}_objects_manifest_sha256" in prov:
                _child(link, str(Path(mesh).parent / "manifest.json"), prov[f"{role}_objects_manifest_sha256"],
                       root, seen)
    else:
        for key, sha in sorted(prov.items()):
            if key.startswith("sha256:"):
                _child(link, key[len("sha256:"):], sha, root, seen)


def _manifest(full: Path, link: Link, root: Path, seen: dict) -> None:
    m = json.loads(full.read_text())
    link.info = {k: m[k] for k in ("category", "seed", "counts") if k in m}
    if "shards" in m:                     # NDF training data: every shard, then its sources
        bad = [s["file"] for s in m["shards"]
               if not (full.parent / s["file"]).is_file() or sha256_file(full.parent / s["file"]) != s["sha256"]]
        link.checks.append((f"{len(m['shards'])} shards", OK if not bad else f"{MISMATCH} ({', '.join(bad[:5])})"))
        data_root = Path(link.path).parents[2]
        cat = m["category"]
        for stage, key in (("objects", "objects_manifest_sha256"), ("sdf", "sdf_manifest_sha256")):
            if key in m:
                _child(link, str(data_root / stage / cat / "manifest.json"), m[key], root, seen)
    elif "content_sha256" in m:           # objects / SDF samples: the directory's content
        same = sha256_tree(full.parent, exclude=("manifest.json",)) == m["content_sha256"]
        link.checks.append(("directory content", OK if same else MISMATCH))


_READERS = {"metrics": _metrics, "training metrics": _release_metrics, "ndf evaluation": _ndf_evaluation,
            "checkpoint": _checkpoint, "energy": _energy, "targets": _targets, "demo": _mcap, "rollout": _mcap,
            "manifest": _manifest}


def render(link: Link, prefix: str = "", last: bool = True, top: bool = True) -> str:
    """The tree as text, one line per file: path, kind, status, then what it records."""
    info = ", ".join(f"{k} {str(v)[:12] if k in ('git_rev', 'config_sha256') else v}"
                     for k, v in link.info.items() if v is not None)
    checks = "; ".join(f"{what}: {s}" for what, s in link.checks)
    line = f"{link.path} [{link.kind}] {link.status}" + (f"; {checks}" if checks else "") + (f" ({info})" if info else "")
    branch = "" if top else ("`- " if last else "|- ")
    lines = [prefix + branch + line]
    child_prefix = prefix + ("" if top else ("   " if last else "|  "))
    for i, c in enumerate(link.children):
        lines.append(render(c, child_prefix, i == len(link.children) - 1, False))
    return "\n".join(lines)
