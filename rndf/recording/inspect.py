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


def summarise_mcap(path: str | Path) -> dict:
    """Topics (schema, message count, time range) and metadata of an MCAP demo or rollout."""
    from rndf.recording.foxglove import read_mcap

    mc = read_mcap(path)
    if not mc.messages:
        raise RndfError(f"MCAP file {path} holds no messages (truncated?)")
    topics = {topic: {"schema": mc.schemas.get(topic, ""), "messages": len(msgs),
                      "first_s": msgs[0][0] * 1e-9, "last_s": msgs[-1][0] * 1e-9}
              for topic, msgs in sorted(mc.messages.items())}
    return {"topics": topics, "metadata": mc.metadata}


def summary_text(path: str | Path) -> str:
    """A human-readable summary of a .rrd or .mcap file (what `pipelines.inspect_recording` prints)."""
    path = Path(path)
    if path.suffix == ".rrd":
        rows = summarise_rrd(path)
        lines = [f"{path}: Rerun recording, {len(rows)} entities"]
        for entity, e in rows.items():
            where = "static" if e["static"] else ", ".join(e["timelines"])
            lines.append(f"  {entity}: {e['rows']} rows ({where})")
        return "\n".join(lines)
    if path.suffix == ".mcap":
        s = summarise_mcap(path)
        n = sum(t["messages"] for t in s["topics"].values())
        lines = [f"{path}: MCAP, {len(s['topics'])} topics, {n} messages"]
        for topic, t in s["topics"].items():
            lines.append(f"  {topic} [{t['schema']}]: {t['messages']} messages, "
                         f"{t['first_s']:.3f}-{t['last_s']:.3f} s")
        for name, record in s["metadata"].items():
            lines.append(f"  metadata {name}:")
            lines += [f"    {k}: {v}" for k, v in sorted(record.items())]
        return "\n".join(lines)
    raise RndfError(f"{path}: not a recording (expected a .rrd or .mcap file)")
