"""An evaluation's per-trial records on disk: `trials.jsonl` (a finished run) and
`trials.partial.jsonl` (a running or killed one: a resume header line, then a record per judged
trial). Each record is a `rndf.evaluation.records.TrialRecord` as JSON, one per line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

from rndf.evaluation.records import TrialRecord

PARTIAL = "trials.partial.jsonl"


def record_line(record: TrialRecord) -> str:
    return json.dumps(record.to_json(), sort_keys=True) + "\n"


def parse_records(lines: Iterable[str]) -> list[TrialRecord]:
    """The records of `lines`; a line cut short (a run killed while writing it) is skipped."""
    records = []
    for line in lines:
        try:
            d = json.loads(line)
        except json.JSONDecodeError:
            continue
        records.append(TrialRecord.from_json(d))
    return records


def read_records(path: str | Path) -> list[TrialRecord]:
    """The records of a finished run's trials.jsonl."""
    return parse_records(Path(path).read_text().splitlines())


def read_partial_log(path: str | Path) -> tuple[dict, list[TrialRecord]]:
    """(header, records) of a partial log; the header is {} where its first line is unreadable."""
    lines = Path(path).read_text().splitlines()
    try:
        header = json.loads(lines[0]) if lines else {}
    except json.JSONDecodeError:
        header = {}
    return header, parse_records(lines[1:])
