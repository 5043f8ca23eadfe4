"""A Rerun recording (.rrd) of one relational trial: clouds, every init's query points over the
optimisation, per-init losses, the chosen init, the localised frames, the predicted child pose
and the outcome.

Entity paths:
    world/parent/cloud, world/child/cloud              observed clouds (Points3D)
    world/<role>/query/init_<k>                        query points of init k (opt_iter timeline)
    world/<role>/query/best                            the chosen init's final query points
    world/<role>/frame                                 the localised frame (Transform3D + axes)
    world/child/predicted                              the child's cloud moved by T_B
    opt/<role>/loss/init_<k>                           loss of init k (Scalars, opt_iter timeline)
    outcome                                            success criteria (TextDocument)

Only every `every`-th iteration (and the last) is logged, which bounds the file size.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from rndf.geometry import transform_points

TIMELINE = "opt_iter"
COLORS = {"parent": [90, 140, 220], "child": [230, 120, 60]}


def default_blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(name="scene", origin="world"),
                                        rrb.TimeSeriesView(name="loss", origin="opt"),
                                        column_shares=[3, 2]), collapse_panels=True)


class RrdFile:
    """A Rerun recording stream saved to `path`: written under a temporary name, renamed into
    place by `close()`, so a half-written .rrd never carries the final name."""

    def __init__(self, path: str | Path, recording_id: str | None = None, blueprint=None,
                 application_id: str = "rndf"):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id or self.path.stem,
                                      send_properties=False)
        self._tmp = self.path.with_name(f".{self.path.name}.tmp")
        self.rec.save(self._tmp, default_blueprint=blueprint)

    def close(self) -> Path:
        self.rec.flush()
        self.rec.disconnect()
        self._tmp.replace(self.path)
        return self.path

    def abort(self) -> None:
        """Stop the stream and remove the partial file: nothing is left under either name."""
        try:
            self.rec.disconnect()
        finally:
            self._tmp.unlink(missing_ok=True)


class TrialRecorder(RrdFile):
    def __init__(self, path: str | Path, every: int = 5, application_id: str = "rndf",
                 recording_id: str | None = None):
        super().__init__(path, recording_id, default_blueprint(), application_id)
        self.every = max(1, int(every))
        self._last: dict[str, int] = {}

    def clouds(self, parent_points: np.ndarray, child_points: np.ndarray) -> None:
        for role, pts in (("parent", parent_points), ("child", child_points)):
            self.rec.log(f"world/{role}/cloud", rr.Points3D(np.asarray(pts, np.float32), radii=0.002,
                                                            colors=COLORS[role]), static=True)

    def localization_callback(self, role: str, n_iters: int):
        """A `localize_frame` callback that logs every k-th iteration of every init."""

        def callback(it: int, X, losses) -> None:
            if it % self.every and it != n_iters:
                return
            self.rec.set_time(TIMELINE, sequence=it)
            X, losses = np.asarray(X, np.float32), np.asarray(losses, np.float64)
            for k in range(len(X)):
                self.rec.log(f"world/{role}/query/init_{k}", rr.Points3D(X[k], radii=0.0015))
                self.rec.log(f"opt/{role}/loss/init_{k}", rr.Scalars(losses[k]))
            self._last[role] = it
        return callback

    def localized(self, role: str, result, query: np.ndarray) -> None:
        it = self._last.get(role, 0)
        self.rec.set_time(TIMELINE, sequence=it)
        pose = result.pose
        best = transform_points(pose, np.asarray(query))
        self.rec.log(f"world/{role}/query/best", rr.Points3D(best.astype(np.float32), radii=0.003,
                                                             colors=[40, 200, 80]))
        self.rec.log(f"world/{role}/frame", rr.Transform3D(translation=pose[:3, 3], mat3x3=pose[:3, :3]),
                     rr.TransformAxes3D(0.05))
        self.rec.log(f"opt/{role}/best_init", rr.TextDocument(f"init {result.best_init}, loss {result.loss:.5f}"),
                     static=True)

    def outcome(self, T_B: np.ndarray | None, child_points: np.ndarray, record: dict) -> None:
        self.rec.set_time(TIMELINE, sequence=max(self._last.values(), default=0))
        if T_B is not None:
            moved = transform_points(T_B, np.asarray(child_points))
            self.rec.log("world/child/predicted", rr.Points3D(moved.astype(np.float32), radii=0.002,
                                                              colors=[240, 200, 40]))
        keys = ("success", "contact", "upright", "no_penetration", "upright_angle_deg", "penetration_m",
                "error")
        text = json.dumps({k: record[k] for k in keys if k in record}, indent=1, default=str)
        self.rec.log("outcome", rr.TextDocument(text), static=True)
