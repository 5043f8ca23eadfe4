"""An MCAP demo or rollout (Foxglove protobuf schemas) as a Rerun recording (.rrd).

Each topic becomes an entity under `world/` (`/parent/cloud` -> `world/parent/cloud`) on a `time`
timeline (the MCAP log time): point clouds as Points3D, poses and frame transforms as
Transform3D with axes, logs as TextLog; metadata records become static text documents under
`metadata/`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import rerun as rr

from rndf.errors import RndfError
from rndf.recording.foxglove import cloud_array, pose_array, read_mcap, transform_array
from rndf.recording.rerun_trace import COLORS, RrdFile

TIMELINE = "time"


def _entity(topic: str) -> str:
    return "world/" + topic.strip("/")


def _color(topic: str):
    for role, color in COLORS.items():
        if topic.startswith(f"/{role}/"):
            return color
    return None


def mcap_to_rrd(path: str | Path, out: str | Path | None = None) -> Path:
    """Convert `path` (.mcap) to `out` (default: the same name with .rrd), written atomically."""
    path = Path(path)
    out = Path(out) if out is not None else path.with_suffix(".rrd")
    mc = read_mcap(path)
    if not mc.messages:
        raise RndfError(f"MCAP file {path} holds no messages (truncated?)")
    f = RrdFile(out, recording_id=path.stem)
    rec = f.rec
    try:
        for topic, msgs in sorted(mc.messages.items()):
            schema = mc.schemas.get(topic, "")
            for t_ns, msg in msgs:
                rec.set_time(TIMELINE, duration=t_ns * 1e-9)
                if schema == "foxglove.PointCloud":
                    rec.log(_entity(topic), rr.Points3D(cloud_array(msg).astype(np.float32), radii=0.002,
                                                        colors=_color(topic)))
                elif schema in ("foxglove.PoseInFrame", "foxglove.FrameTransform"):
                    T = pose_array(msg.pose) if schema == "foxglove.PoseInFrame" else transform_array(msg)
                    rec.log(_entity(topic), rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]),
                            rr.TransformAxes3D(0.05))
                elif schema == "foxglove.Log":
                    rec.log(_entity(topic), rr.TextLog(msg.message))
        for name, record in sorted(mc.metadata.items()):
            rec.log(f"metadata/{name}", rr.TextDocument(json.dumps(record, indent=1, sort_keys=True)),
                    static=True)
    except BaseException:
        f.abort()
        raise
    return f.close()
