"""Where an artefact came from: git revision, config hash, source hash."""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def git_revision() -> dict:
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True,
                              timeout=10).stdout.strip()

    try:
        rev = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        rev, dirty = "", False
    return {"git_rev": rev or "unknown", "git_dirty": dirty}


def source_hash(packages: tuple[str, ...] = ("rndf", "pipelines")) -> str:
    """sha256 over the project's Python sources (paths and bytes): equal only for the same code."""
    h = hashlib.sha256()
    for path in sorted(p for pkg in packages for p in (REPO / pkg).rglob("*.py")):
        h.update(str(path.relative_to(REPO)).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def config_hash(cfg: dict) -> str:
    return hashlib.sha256(json.dumps(cfg, sort_keys=True, default=str).encode()).hexdigest()


RUN_PROVENANCE = "provenance.json"


def run_provenance(run_dir) -> dict:
    """The provenance an evaluation run dir records beside its metrics (`provenance.json`: git
    revision, config and source hashes, every input file's sha256, the resume key); {} if none."""
    import json
    from pathlib import Path

    path = Path(run_dir) / RUN_PROVENANCE
    return json.loads(path.read_text()) if path.is_file() else {}
