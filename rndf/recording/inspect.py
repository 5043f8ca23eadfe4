"""Read recordings back: what a .rrd holds (entities, rows, timelines), with clear errors."""

from __future__ import annotations

from pathlib import Path

from rndf.errors import RndfError


def summarise_rrd(path: str | Path) -> dict:
    """{entity path: {"rows": n, "static": bool, "timelines": [...]}} of a Rerun recording."""
    from rerun.chunk import RrdReader

    path = Path(path)
    if not path.is_file():
        raise RndfError(f"recording {path} does not exist")
    try:
        chunks = RrdReader(path).stream().to_chunks()
    except Exception as exc:   # the reader raises several types for damaged files
        raise RndfError(f"recording {path} is not a readable .rrd file ({type(exc).__name__}: {exc})") from None
    out: dict[str, dict] = {}
    for c in chunks:
        e = out.setdefault(str(c.entity_path), {"rows": 0, "static": True, "timelines": set()})
        e["rows"] += c.num_rows
        e["static"] &= bool(c.is_static)
        e["timelines"] |= set(c.timeline_names)
    if not out:
        raise RndfError(f"recording {path} holds no data (truncated?)")
    return {k: {**v, "timelines": sorted(v["timelines"])} for k, v in sorted(out.items())}
