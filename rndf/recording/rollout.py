"""An evaluation trial as an MCAP rollout (Foxglove protobuf schemas), and the per-trial fan-out
to every recorder that is switched on.

Rollout topics (frame `world`; the trial's clock: observation at t = 0, the released child from
t = 1 s on the physics time step, the upside-down check after a 1 s gap):

    /parent/cloud, /child/cloud    foxglove.PointCloud      segmented observed clouds (t = 0)
    /relation/T_B                  foxglove.FrameTransform  predicted T_B, world -> child_goal (t = 0)
    /parent/pose, /child/pose      foxglove.PoseInFrame     canonical frames over the settle and the
                                                            upside-down check, every `every` steps
    /robot/joints                  foxglove.Log             eval.execution robot / grasp: the Panda's 7 joint
                                                            angles and finger opening (JSON), every `every`
                                                            physics steps from t = 1 s; the check follows
    /check/phase                   foxglove.Log             "robot" / "settle" / "upside_down" at their starts
    /outcome                       foxglove.Log             the trial record's criteria (JSON), last

Metadata records: `trial` (task, method, pose mode, index, instances), `outcome` (criteria) and
`provenance` (git revision, config hash, checkpoint / targets / data manifest hashes).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from rndf.recording.foxglove import cloud_msg, log_msg, pose_in_frame, transform_msg

RELEASE_NS = 1_000_000_000
PHASE_GAP_NS = 1_000_000_000
OUTCOME_KEYS = ("success", "contact", "upright", "no_penetration", "upright_angle_deg", "penetration_m",
                "fell_away", "touches_parent", "touches_table", "error")


class RolloutWriter:
    """Writes one trial's MCAP file to a temporary name, renamed into place by `close()`."""

    def __init__(self, path: str | Path, trial: dict, provenance: dict, every: int = 10):
        from mcap_protobuf.writer import Writer

        self.path, self.trace_every = Path(path), max(1, int(every))
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.with_name(f".{self.path.name}.tmp")
        self._file = open(self._tmp, "wb")
        self._w = Writer(self._file)
        self._trial = {k: str(v) for k, v in trial.items()}
        self._provenance = {k: str(v) for k, v in sorted(provenance.items())}
        self._phase_start = {"settle": RELEASE_NS}
        self._t_last = RELEASE_NS

    def _write(self, topic: str, msg, t_ns: int) -> None:
        self._w.write_message(topic, msg, t_ns, t_ns)
        self._t_last = max(self._t_last, t_ns)

    def clouds(self, parent_points: np.ndarray, child_points: np.ndarray) -> None:
        self._write("/parent/cloud", cloud_msg(parent_points, 0), 0)
        self._write("/child/cloud", cloud_msg(child_points, 0), 0)

    def prediction(self, T_B: np.ndarray) -> None:
        self._write("/relation/T_B", transform_msg(np.asarray(T_B, float), 0), 0)

    def sim_trace(self, phase: str, step: int, dt: float, parent_pose: np.ndarray,
                  child_pose: np.ndarray) -> None:
        """Poses at physics step `step` of `phase` ("settle" or "upside_down"); the success check
        calls this every `trace_every` steps."""
        if phase not in self._phase_start:
            self._phase_start[phase] = self._t_last + PHASE_GAP_NS
        start = self._phase_start[phase]
        if step == 0:
            self._write("/check/phase", log_msg(phase, start, "check"), start)
        t = start + int(round(step * dt * 1e9))
        self._write("/parent/pose", pose_in_frame(parent_pose, t), t)
        self._write("/child/pose", pose_in_frame(child_pose, t), t)

    def robot_trace(self, joints: np.ndarray, fingers: np.ndarray, dt: float) -> None:
        """The robot's motion (T, 7) joint angles and (T,) finger openings, one per physics step,
        before the success check (which then starts a gap after it)."""
        self._write("/check/phase", log_msg("robot", RELEASE_NS, "check"), RELEASE_NS)
        for k in range(0, len(joints), self.trace_every):
            t = RELEASE_NS + int(round(k * dt * 1e9))
            msg = json.dumps({"q": np.round(np.asarray(joints[k], float), 5).tolist(),
                              "fingers": round(float(fingers[k]), 5)})
            self._write("/robot/joints", log_msg(msg, t, "robot"), t)
        self._phase_start["settle"] = self._t_last + PHASE_GAP_NS

    def outcome(self, T_B, child_points, record: dict) -> None:
        out = {k: record[k] for k in OUTCOME_KEYS if k in record}
        t = self._t_last + 1
        self._write("/outcome", log_msg(json.dumps(out, sort_keys=True, default=str), t, "outcome"), t)
        self._w.add_metadata("outcome", {k: json.dumps(v, default=str) for k, v in out.items()})

    def close(self) -> Path:
        try:
            self._w.add_metadata("trial", self._trial)
            self._w.add_metadata("provenance", self._provenance)
            self._w.finish()
        finally:
            self._file.close()
        self._tmp.replace(self.path)
        return self.path


class TrialRecording:
    """The recorders of one trial (Rerun trace, MCAP rollout, either or both) behind one interface:
    each call goes to those recorders that take it."""

    def __init__(self, *recorders):
        self.recorders = [r for r in recorders if r is not None]

    def _each(self, method: str):
        return [getattr(r, method) for r in self.recorders if hasattr(r, method)]

    def clouds(self, parent_points, child_points) -> None:
        for f in self._each("clouds"):
            f(parent_points, child_points)

    def prediction(self, T_B) -> None:
        for f in self._each("prediction"):
            f(T_B)

    @property
    def traces_optimisation(self) -> bool:
        return bool(self._each("localization_callback"))

    def localization_callback(self, role: str, n_iters: int):
        callbacks = [f(role, n_iters) for f in self._each("localization_callback")]

        def callback(it, X, losses):
            for cb in callbacks:
                cb(it, X, losses)
        return callback

    def localized(self, role: str, result, query) -> None:
        for f in self._each("localized"):
            f(role, result, query)

    @property
    def trace_every(self) -> int:
        return min((r.trace_every for r in self.recorders if hasattr(r, "trace_every")), default=10)

    def sim_trace(self, phase, step, dt, parent_pose, child_pose) -> None:
        for f in self._each("sim_trace"):
            f(phase, step, dt, parent_pose, child_pose)

    def robot_trace(self, joints, fingers, dt) -> None:
        for f in self._each("robot_trace"):
            f(joints, fingers, dt)

    def outcome(self, T_B, child_points, record: dict) -> None:
        for f in self._each("outcome"):
            f(T_B, child_points, record)

    def close(self) -> list[Path]:
        return [r.close() for r in self.recorders]
