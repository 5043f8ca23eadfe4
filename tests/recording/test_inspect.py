"""Inspecting and converting recordings: summaries of .rrd / .mcap, MCAP -> .rrd, bad files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rndf.errors import RndfError
from rndf.recording import RolloutWriter
from rndf.recording.convert import mcap_to_rrd
from rndf.recording.inspect import summarise_mcap, summarise_rrd, summary_text

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def rollout(tmp_path):
    w = RolloutWriter(tmp_path / "trial.mcap", {"task": "bowl_on_mug", "trial": 0}, {"git_rev": "abc"}, every=5)
    w.clouds(np.random.rand(40, 3), np.random.rand(30, 3))
    w.prediction(np.eye(4))
    for phase, n in (("settle", 12), ("upside_down", 6)):
        for step in [*range(0, n, 5), n]:
            w.sim_trace(phase, step, 1 / 240, np.eye(4), np.eye(4))
    w.outcome(np.eye(4), None, {"success": False, "contact": False, "error": "none"})
    return w.close()


def test_mcap_summary_lists_topics_counts_and_the_outcome(rollout):
    s = summarise_mcap(rollout)
    assert s["topics"]["/child/pose"] == {"schema": "foxglove.PoseInFrame", "messages": 7,
                                          "first_s": 1.0, "last_s": pytest.approx(2.0 + 12 / 240 + 6 / 240)}
    assert s["topics"]["/relation/T_B"]["schema"] == "foxglove.FrameTransform"
    assert s["metadata"]["outcome"]["success"] == "false"
    text = summary_text(rollout)
    assert "/parent/cloud [foxglove.PointCloud]: 1 messages" in text and "git_rev: abc" in text


def test_mcap_converts_to_an_rrd_with_one_entity_per_topic(rollout, tmp_path):
    out = mcap_to_rrd(rollout, tmp_path / "conv" / "trial.rrd")
    rows = summarise_rrd(out)
    assert rows["/world/child/pose"]["rows"] == 7 and "time" in rows["/world/child/pose"]["timelines"]
    assert rows["/world/parent/cloud"]["rows"] == 1 and rows["/world/outcome"]["rows"] == 1
    assert rows["/metadata/provenance"]["static"]
    assert [p.name for p in (tmp_path / "conv").iterdir()] == ["trial.rrd"]


def test_commands_name_the_bad_file_and_exit_2(rollout, tmp_path):
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(rollout.read_bytes()[:100])
    for module, args in (("inspect_recording", [str(bad)]), ("convert_recording", [str(bad)]),
                         ("inspect_recording", [str(tmp_path / "notes.txt")])):
        proc = subprocess.run([sys.executable, "-m", f"pipelines.{module}", *args], cwd=REPO,
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert "Traceback" not in proc.stderr and Path(args[0]).name in proc.stderr
    assert not (tmp_path / "cut.rrd").exists()
    with pytest.raises(RndfError, match="cut.mcap"):
        summarise_mcap(bad)


def test_a_conversion_that_fails_midway_leaves_no_file_behind(rollout, tmp_path, monkeypatch):
    import rndf.recording.convert as convert

    def broken(msg):
        raise RuntimeError("bad cloud")
    monkeypatch.setattr(convert, "cloud_array", broken)
    with pytest.raises(RuntimeError, match="bad cloud"):
        mcap_to_rrd(rollout, tmp_path / "conv" / "trial.rrd")
    assert list((tmp_path / "conv").iterdir()) == []        # neither trial.rrd nor its .tmp
