"""A demonstration as an MCAP file with Foxglove protobuf schemas.

Topics (frame `world`; the start configuration is logged at t = 0 s, the final one at t = 1 s):

    /parent/cloud, /child/cloud      foxglove.PointCloud   segmented observed clouds (x, y, z float32)
    /parent/pose, /child/pose        foxglove.PoseInFrame  canonical (mesh) frame of each object
    /relation/T_B                    foxglove.FrameTransform  world transform taking the child's start
                                                           pose to its final pose (t = 1 s only)
    /relation/keypoint               foxglove.PoseInFrame  x_AB, on the labelled demo only (t = 1 s)

Metadata records: `demo` (task, index, object ids, mesh files, scales, the success check's result)
and `provenance` (git revision, config hash, objects manifests). Timestamps are fixed, so the
same demo gives the same bytes.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from scipy.spatial.transform import Rotation

from rndf.errors import RndfError
from rndf.io import atomic_path

START_NS, FINAL_NS = 0, 1_000_000_000
FRAME = "world"


@dataclass
class Demo:
    task: str
    index: int
    parent_id: str
    child_id: str
    parent_mesh: str
    child_mesh: str
    parent_start: np.ndarray          # 4x4 poses of the canonical frames
    child_start: np.ndarray
    parent_final: np.ndarray
    child_final: np.ndarray
    parent_start_cloud: np.ndarray    # (N, 3) world
    child_start_cloud: np.ndarray
    parent_final_cloud: np.ndarray
    child_final_cloud: np.ndarray
    keypoint: np.ndarray | None = None  # x_AB (3,), on the labelled demo
    parent_scale: float = 1.0
    child_scale: float = 1.0
    success: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)

    @property
    def T_B(self) -> np.ndarray:
        """World transform that moves the child from its start pose to its final pose."""
        return self.child_final @ np.linalg.inv(self.child_start)


# -- protobuf conversion -----------------------------------------------------------------------
def _pose_msg(T: np.ndarray) -> Pose:
    q = Rotation.from_matrix(T[:3, :3]).as_quat()   # x, y, z, w
    msg = Pose()
    msg.position.x, msg.position.y, msg.position.z = (float(v) for v in T[:3, 3])
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = (float(v) for v in q)
    return msg


def _pose_array(msg: Pose) -> np.ndarray:
    T = np.eye(4)
    o = msg.orientation
    T[:3, :3] = Rotation.from_quat([o.x, o.y, o.z, o.w]).as_matrix()
    T[:3, 3] = [msg.position.x, msg.position.y, msg.position.z]
    return T


def _cloud_msg(points: np.ndarray, t_ns: int) -> PointCloud:
    msg = PointCloud(frame_id=FRAME, point_stride=12)
    msg.timestamp.FromNanoseconds(t_ns)
    msg.pose.orientation.w = 1.0
    for i, name in enumerate("xyz"):
        msg.fields.append(PackedElementField(name=name, offset=4 * i, type=PackedElementField.FLOAT32))
    msg.data = np.ascontiguousarray(points, dtype="<f4").tobytes()
    return msg


def _cloud_array(msg: PointCloud) -> np.ndarray:
    names = [f.name for f in msg.fields[:3]]
    if names != ["x", "y", "z"] or msg.point_stride != 12:
        raise RndfError("point cloud message is not packed float32 x, y, z")
    return np.frombuffer(msg.data, dtype="<f4").reshape(-1, 3).astype(np.float64)


def _pose_in_frame(T: np.ndarray, t_ns: int) -> PoseInFrame:
    msg = PoseInFrame(frame_id=FRAME, pose=_pose_msg(T))
    msg.timestamp.FromNanoseconds(t_ns)
    return msg


def _transform(T: np.ndarray, t_ns: int) -> FrameTransform:
    q = Rotation.from_matrix(T[:3, :3]).as_quat()
    msg = FrameTransform(parent_frame_id=FRAME, child_frame_id="child_goal")
    msg.timestamp.FromNanoseconds(t_ns)
    msg.translation.x, msg.translation.y, msg.translation.z = (float(v) for v in T[:3, 3])
    msg.rotation.x, msg.rotation.y, msg.rotation.z, msg.rotation.w = (float(v) for v in q)
    return msg


# -- files -------------------------------------------------------------------------------------
def write_demo(path: str | Path, demo: Demo) -> Path:
    """Write `demo` to `path` atomically (a temporary file renamed when complete)."""
    from mcap_protobuf.writer import Writer

    path = Path(path)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            w = Writer(f)
            for t, when in ((START_NS, "start"), (FINAL_NS, "final")):
                for role in ("parent", "child"):
                    w.write_message(f"/{role}/cloud", _cloud_msg(getattr(demo, f"{role}_{when}_cloud"), t), t, t)
                    w.write_message(f"/{role}/pose", _pose_in_frame(getattr(demo, f"{role}_{when}"), t), t, t)
            w.write_message("/relation/T_B", _transform(demo.T_B, FINAL_NS), FINAL_NS, FINAL_NS)
            if demo.keypoint is not None:
                kp = np.eye(4)
                kp[:3, 3] = demo.keypoint
                w.write_message("/relation/keypoint", _pose_in_frame(kp, FINAL_NS), FINAL_NS, FINAL_NS)
            w.add_metadata("demo", {
                "task": demo.task, "index": str(demo.index), "parent_id": demo.parent_id,
                "child_id": demo.child_id, "parent_mesh": demo.parent_mesh, "child_mesh": demo.child_mesh,
                "parent_scale": repr(float(demo.parent_scale)), "child_scale": repr(float(demo.child_scale)),
                "success": json.dumps(demo.success, sort_keys=True)})
            w.add_metadata("provenance", {k: str(v) for k, v in sorted(demo.provenance.items())})
            w.finish()
    return path


def read_demo(path: str | Path) -> Demo:
    """A demo back from its MCAP file; a missing, truncated or foreign file is a clear error."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    path = Path(path)
    if not path.is_file():
        raise RndfError(f"demo {path} does not exist; run `python -m pipelines.make_demos` first")
    messages: dict[tuple[str, int], object] = {}
    meta: dict[str, dict] = {}
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, message, decoded in reader.iter_decoded_messages():
                messages[(channel.topic, message.log_time)] = decoded
            for record in reader.iter_metadata():
                meta[record.name] = dict(record.metadata)
    except RndfError:
        raise
    except Exception as exc:   # the mcap reader raises many types for damaged files
        raise RndfError(f"demo {path} is not a readable MCAP file ({type(exc).__name__}: {exc}); "
                        "regenerate it with `python -m pipelines.make_demos`") from None
    try:
        d = meta["demo"]
        get = lambda topic, t: messages[(topic, t)]   # noqa: E731
        kp = messages.get(("/relation/keypoint", FINAL_NS))
        return Demo(
            task=d["task"], index=int(d["index"]), parent_id=d["parent_id"], child_id=d["child_id"],
            parent_mesh=d["parent_mesh"], child_mesh=d["child_mesh"],
            parent_start=_pose_array(get("/parent/pose", START_NS).pose),
            child_start=_pose_array(get("/child/pose", START_NS).pose),
            parent_final=_pose_array(get("/parent/pose", FINAL_NS).pose),
            child_final=_pose_array(get("/child/pose", FINAL_NS).pose),
            parent_start_cloud=_cloud_array(get("/parent/cloud", START_NS)),
            child_start_cloud=_cloud_array(get("/child/cloud", START_NS)),
            parent_final_cloud=_cloud_array(get("/parent/cloud", FINAL_NS)),
            child_final_cloud=_cloud_array(get("/child/cloud", FINAL_NS)),
            keypoint=None if kp is None else _pose_array(kp.pose)[:3, 3],
            parent_scale=float(d["parent_scale"]), child_scale=float(d["child_scale"]),
            success=json.loads(d["success"]), provenance=meta.get("provenance", {}))
    except (KeyError, ValueError, RndfError) as exc:
        raise RndfError(f"demo {path} lacks what a demo needs ({type(exc).__name__}: {exc}); "
                        "regenerate it with `python -m pipelines.make_demos`") from None


def read_demos(demo_dir: str | Path, task: str | None = None) -> list[Demo]:
    """All demos `demo_*.mcap` in a directory, in index order; optionally checks their task."""
    demo_dir = Path(demo_dir)
    paths = sorted(demo_dir.glob("demo_*.mcap"))
    if not paths:
        raise RndfError(f"no demos (demo_*.mcap) in {demo_dir}; run `python -m pipelines.make_demos`")
    demos = [read_demo(p) for p in paths]
    if task is not None:
        wrong = [p.name for p, d in zip(paths, demos) if d.task != task]
        if wrong:
            raise RndfError(f"{demo_dir}: {', '.join(wrong)} are demos of another task, not {task}")
    return demos
