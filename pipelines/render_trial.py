"""Render one evaluation trial's settled state (parent and child where the physics check left
them, from the trial's record) as a PNG with PyBullet's CPU renderer.

    python -m pipelines.render_trial metrics/matrix/mug_on_rack/upright/rndf --trial 0 -o OUT.png
"""

from __future__ import annotations

import argparse
import sys

from rndf.errors import RndfError


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir", help="an evaluation run dir (trials.jsonl, metrics.json, provenance.json)")
    ap.add_argument("--trial", type=int, default=0)
    ap.add_argument("-o", "--out", required=True, help="the PNG to write")
    ap.add_argument("--objects-dir", help="where the run's instances are (default: the run's own)")
    ap.add_argument("--size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"))
    ap.add_argument("--yaw", type=float, default=140.0, help="camera yaw about the parent (degrees)")
    ap.add_argument("--pitch", type=float, default=-15.0, help="camera pitch (degrees)")
    ap.add_argument("--distance", type=float, default=0.55, help="camera distance from the parent (m)")
    args = ap.parse_args()
    from rndf.sim.snapshot import render_trial

    try:
        out = render_trial(args.run_dir, args.trial, args.out, args.objects_dir, tuple(args.size),
                           args.yaw, args.pitch, args.distance)
    except RndfError as exc:
        print(f"render_trial: error: {exc}", file=sys.stderr)
        sys.exit(2)
    print(f"render_trial: wrote {out}")


if __name__ == "__main__":
    main()
