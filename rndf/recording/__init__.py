"""Recordings of what the system did: Rerun traces (.rrd) and MCAP rollouts.

Imported lazily, so that code which never records does not load rerun.
"""

__all__ = ["TrialRecorder", "RolloutWriter", "TrialRecording"]


def __getattr__(name):
    if name == "TrialRecorder":
        from rndf.recording.rerun_trace import TrialRecorder
        return TrialRecorder
    if name in ("RolloutWriter", "TrialRecording"):
        from rndf.recording import rollout
        return getattr(rollout, name)
    raise AttributeError(name)
