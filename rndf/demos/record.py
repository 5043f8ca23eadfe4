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

from rndf.errors import RndfError
from rndf.geometry import transform_points
from rndf.io import atomic_path
from rndf.recording.foxglove import (cloud_array, cloud_msg, pose_array, pose_in_frame, read_mcap,
                                     transform_msg)

START_NS, FINAL_NS = 0, 1_000_000_000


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

    def placed_clouds(self, source: str = "final") -> tuple[np.ndarray, np.ndarray]:
        """(parent, child) clouds in the placed configuration: as observed there (`final`), or
        observed before placing and moved by each object's own motion, the child's being T_B
        (`start`). Placed, each object hides part of the other (the bowl covers the mug's
        opening, the peg the handle); apart, they look as they do at test time."""
        if source == "final":
            return self.parent_final_cloud, self.child_final_cloud
        if source != "start":
            raise RndfError(f"clouds_from must be final or start, not '{source}'")
        parent_motion = self.parent_final @ np.linalg.inv(self.parent_start)
        return (transform_points(parent_motion, self.parent_start_cloud),
                transform_points(self.T_B, self.child_start_cloud))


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
                    w.write_message(f"/{role}/cloud", cloud_msg(getattr(demo, f"{role}_{when}_cloud"), t), t, t)
                    w.write_message(f"/{role}/pose", pose_in_frame(getattr(demo, f"{role}_{when}"), t), t, t)
            w.write_message("/relation/T_B", transform_msg(demo.T_B, FINAL_NS), FINAL_NS, FINAL_NS)
            if demo.keypoint is not None:
                kp = np.eye(4)
                kp[:3, 3] = demo.keypoint
                w.write_message("/relation/keypoint", pose_in_frame(kp, FINAL_NS), FINAL_NS, FINAL_NS)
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
    fix = "regenerate it with `python -m pipelines.make_demos`"
    mc = read_mcap(path, "demo", fix)
    try:
        d = mc.metadata["demo"]
        get = mc.first
        kp = mc.messages.get("/relation/keypoint")
        return Demo(
            task=d["task"], index=int(d["index"]), parent_id=d["parent_id"], child_id=d["child_id"],
            parent_mesh=d["parent_mesh"], child_mesh=d["child_mesh"],
            parent_start=pose_array(get("/parent/pose", START_NS).pose),
            child_start=pose_array(get("/child/pose", START_NS).pose),
            parent_final=pose_array(get("/parent/pose", FINAL_NS).pose),
            child_final=pose_array(get("/child/pose", FINAL_NS).pose),
            parent_start_cloud=cloud_array(get("/parent/cloud", START_NS)),
            child_start_cloud=cloud_array(get("/child/cloud", START_NS)),
            parent_final_cloud=cloud_array(get("/parent/cloud", FINAL_NS)),
            child_final_cloud=cloud_array(get("/child/cloud", FINAL_NS)),
            keypoint=None if not kp else pose_array(kp[0][1].pose)[:3, 3],
            parent_scale=float(d["parent_scale"]), child_scale=float(d["child_scale"]),
            success=json.loads(d["success"]), provenance=mc.metadata.get("provenance", {}))
    except (KeyError, ValueError, RndfError) as exc:
        raise RndfError(f"demo {path} lacks what a demo needs ({type(exc).__name__}: {exc}); {fix}") from None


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
