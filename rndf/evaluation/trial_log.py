"""An evaluation's per-trial records on disk: `trials.jsonl` (a finished run) and
`trials.partial.jsonl` (a running or killed one: a resume header line, then a record per judged trial)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

PARTIAL = "trials.partial.jsonl"


def parse_records(lines: Iterable[str]) -> list[dict]:
    """The JSON records of `lines`; a line cut short (a run killed while writing it) is skipped."""
    records = []
    for line in lines:
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


def read_partial_log(path: str | Path) -> tuple[dict, list[dict]]:
    """(header, records) of a partial log; the header is {} where its first line is unreadable."""
    lines = Path(path).read_text().splitlines()
    try:
        header = json.loads(lines[0]) if lines else {}
    except json.JSONDecodeError:
        header = {}
    return header, parse_records(lines[1:])
