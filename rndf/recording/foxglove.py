"""Foxglove protobuf messages from numpy poses and clouds, and MCAP files read back.

Shared by demonstrations (`rndf.demos.record`) and evaluation rollouts (`rndf.recording.rollout`).
Poses are 4x4 world transforms; clouds are (N, 3) float32 x, y, z in frame `world`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from scipy.spatial.transform import Rotation

from rndf.errors import RndfError

FRAME = "world"


def pose_msg(T: np.ndarray) -> Pose:
    q = Rotation.from_matrix(T[:3, :3]).as_quat()   # x, y, z, w
    msg = Pose()
    msg.position.x, msg.position.y, msg.position.z = (float(v) for v in T[:3, 3])
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = (float(v) for v in q)
    return msg


def pose_array(msg: Pose) -> np.ndarray:
    T = np.eye(4)
    o = msg.orientation
    T[:3, :3] = Rotation.from_quat([o.x, o.y, o.z, o.w]).as_matrix()
    T[:3, 3] = [msg.position.x, msg.position.y, msg.position.z]
    return T


def cloud_msg(points: np.ndarray, t_ns: int) -> PointCloud:
    msg = PointCloud(frame_id=FRAME, point_stride=12)
    msg.timestamp.FromNanoseconds(t_ns)
    msg.pose.orientation.w = 1.0
    for i, name in enumerate("xyz"):
        msg.fields.append(PackedElementField(name=name, offset=4 * i, type=PackedElementField.FLOAT32))
    msg.data = np.ascontiguousarray(points, dtype="<f4").tobytes()
    return msg


def cloud_array(msg: PointCloud) -> np.ndarray:
    names = [f.name for f in msg.fields[:3]]
    if names != ["x", "y", "z"] or msg.point_stride != 12:
        raise RndfError("point cloud message is not packed float32 x, y, z")
    return np.frombuffer(msg.data, dtype="<f4").reshape(-1, 3).astype(np.float64)


def pose_in_frame(T: np.ndarray, t_ns: int) -> PoseInFrame:
    msg = PoseInFrame(frame_id=FRAME, pose=pose_msg(T))
    msg.timestamp.FromNanoseconds(t_ns)
    return msg


def transform_msg(T: np.ndarray, t_ns: int, child_frame: str = "child_goal") -> FrameTransform:
    q = Rotation.from_matrix(T[:3, :3]).as_quat()
    msg = FrameTransform(parent_frame_id=FRAME, child_frame_id=child_frame)
    msg.timestamp.FromNanoseconds(t_ns)
    msg.translation.x, msg.translation.y, msg.translation.z = (float(v) for v in T[:3, 3])
    msg.rotation.x, msg.rotation.y, msg.rotation.z, msg.rotation.w = (float(v) for v in q)
    return msg


def transform_array(msg: FrameTransform) -> np.ndarray:
    T = np.eye(4)
    r, t = msg.rotation, msg.translation
    T[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
    T[:3, 3] = [t.x, t.y, t.z]
    return T


def log_msg(text: str, t_ns: int, name: str, level: int = Log.INFO) -> Log:
    msg = Log(level=level, message=text, name=name)
    msg.timestamp.FromNanoseconds(t_ns)
    return msg


@dataclass
class McapContents:
    """Every message of an MCAP file, decoded, in log-time order per topic."""

    path: Path
    messages: dict[str, list[tuple[int, object]]] = field(default_factory=dict)   # topic -> [(ns, msg)]
    schemas: dict[str, str] = field(default_factory=dict)                          # topic -> schema name
    metadata: dict[str, dict] = field(default_factory=dict)

    def first(self, topic: str, t_ns: int | None = None):
        for t, msg in self.messages.get(topic, []):
            if t_ns is None or t == t_ns:
                return msg
        raise KeyError(f"{topic} at {t_ns} ns" if t_ns is not None else topic)


def read_mcap(path: str | Path, what: str = "MCAP file", fix: str = "") -> McapContents:
    """Decode `path`; a missing, truncated or foreign file is an RndfError naming it (and `fix`)."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    path = Path(path)
    hint = f"; {fix}" if fix else ""
    if not path.is_file():
        raise RndfError(f"{what} {path} does not exist{hint}")
    out = McapContents(path)
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
                out.messages.setdefault(channel.topic, []).append((message.log_time, decoded))
                out.schemas[channel.topic] = schema.name if schema is not None else ""
            for record in reader.iter_metadata():
                out.metadata[record.name] = dict(record.metadata)
    except Exception as exc:   # the mcap reader raises many types for damaged files
        raise RndfError(f"{what} {path} is not a readable MCAP file ({type(exc).__name__}: {exc}){hint}") from None
    return out
