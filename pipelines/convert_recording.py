"""Convert an MCAP demo or evaluation rollout to a Rerun recording (.rrd).

    python -m pipelines.convert_recording FILE.mcap [-o OUT.rrd]    # then: rerun OUT.rrd
"""

from __future__ import annotations

import argparse
import sys

from rndf.errors import RndfError


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mcap")
    ap.add_argument("-o", "--out", help="output .rrd (default: next to the input)")
    args = ap.parse_args()
    from rndf.recording.convert import mcap_to_rrd

    try:
        print(f"convert_recording: wrote {mcap_to_rrd(args.mcap, args.out)}")
    except RndfError as exc:
        print(f"convert_recording: error: {exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
