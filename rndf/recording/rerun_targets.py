"""A Rerun recording (.rrd) of target building: every demo's clouds, the query set localised on
each demo in each alignment round, and the alignment losses.

Entity paths (timeline `align_round`; round 0 is the reference pose at the labelled keypoint,
round q >= 1 the q-th alternating-minimisation round):
    demos/demo_<k>/parent/cloud, demos/demo_<k>/child/cloud   final demo clouds (static)
    demos/demo_<k>/keypoint                                   x_AB, on the labelled demo (static)
    demos/demo_<k>/query                                      the query set's pose on demo k
    align/loss/demo_<k>                                       its localisation loss (Scalars)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from rndf.recording.rerun_trace import COLORS, RrdFile

TIMELINE = "align_round"


class TargetsRecorder(RrdFile):
    def __init__(self, path: str | Path, application_id: str = "rndf"):
        blueprint = rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(name="demos", origin="demos"),
                                                 rrb.TimeSeriesView(name="alignment loss", origin="align"),
                                                 column_shares=[3, 2]), collapse_panels=True)
        super().__init__(path, blueprint=blueprint, application_id=application_id)

    def demo(self, k: int, parent_points: np.ndarray, child_points: np.ndarray,
             keypoint: np.ndarray | None = None) -> None:
        base = f"demos/demo_{k:03d}"
        for role, pts in (("parent", parent_points), ("child", child_points)):
            self.rec.log(f"{base}/{role}/cloud", rr.Points3D(np.asarray(pts, np.float32), radii=0.002,
                                                             colors=COLORS[role]), static=True)
        if keypoint is not None:
            self.rec.log(f"{base}/keypoint", rr.Points3D(np.asarray(keypoint, np.float32)[None], radii=0.006,
                                                         colors=[220, 30, 30]), static=True)

    def query_on(self, round_: int, k: int, query_world: np.ndarray, loss: float | None) -> None:
        self.rec.set_time(TIMELINE, sequence=round_)
        self.rec.log(f"demos/demo_{k:03d}/query", rr.Points3D(np.asarray(query_world, np.float32), radii=0.0015,
                                                              colors=[40, 200, 80]))
        if loss is not None:
            self.rec.log(f"align/loss/demo_{k:03d}", rr.Scalars(float(loss)))
