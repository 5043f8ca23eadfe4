"""Recordings of what the system did: Rerun traces (.rrd)."""

from rndf.recording.rerun_trace import TrialRecorder

__all__ = ["TrialRecorder"]
