"""Summarise recordings: the entities of a Rerun .rrd, or the topics, counts and metadata
(outcome, provenance) of an MCAP demo or rollout.

    python -m pipelines.inspect_recording FILE [FILE ...]
"""

from __future__ import annotations

import argparse
import sys

from rndf.errors import RndfError


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", help=".rrd or .mcap files")
    args = ap.parse_args()
    from rndf.recording.inspect import summary_text

    status = 0
    for path in args.files:
        try:
            print(summary_text(path))
        except RndfError as exc:
            print(f"inspect_recording: error: {exc}", file=sys.stderr)
            status = 2
    sys.exit(status)


if __name__ == "__main__":
    main()
