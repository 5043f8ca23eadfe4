"""Demos: verified when made, MCAP round trip, same seed same bytes, clear errors for bad files."""

from __future__ import annotations

import numpy as np
import pytest

from rndf.demos import read_demo, read_demos
from rndf.demos.make import make_demos
from rndf.errors import RndfError
from rndf.objects.instance import list_instances
from rndf.sim import Scene
from rndf.tasks import check_success, load_task


@pytest.fixture(scope="module")
def bowl_demos(tmp_path_factory, objects_dir, scene_cfg):
    task = load_task("bowl_on_mug")
    out = tmp_path_factory.mktemp("demos")
    parents, children = list_instances(objects_dir / "mug", "train"), list_instances(objects_dir / "bowl", "train")
    make_demos(task, parents, children, scene_cfg, 2, 0, out / "a", {"seed": 0})
    make_demos(task, parents, children, scene_cfg, 2, 0, out / "b", {"seed": 0})
    return task, out, parents, children


def test_demos_round_trip_and_pass_the_success_check(bowl_demos, objects_dir, scene_cfg):
    task, out, parents, children = bowl_demos
    demos = read_demos(out / "a", task="bowl_on_mug")
    assert [d.index for d in demos] == [0, 1]
    assert demos[0].keypoint is not None and demos[1].keypoint is None
    by_name = {i.name: i for i in [*parents, *children]}
    with Scene(scene_cfg) as scene:
        for d in demos:
            assert np.allclose(d.T_B @ d.child_start, d.child_final, atol=1e-5)
            assert len(d.parent_final_cloud) > 500 and len(d.child_final_cloud) > 500
            # the child's final cloud lies where its final pose says
            lo, hi = (np.asarray(b) for b in by_name[d.child_id].meta["bounds"])
            local = (d.child_final_cloud - d.child_final[:3, 3]) @ d.child_final[:3, :3]
            assert (local > lo - 0.01).all() and (local < hi + 0.01).all()
            res = check_success(scene, by_name[d.parent_id], by_name[d.child_id], d.parent_final,
                                d.child_final, task.success, relation=task.relation)
            assert res.success and d.success["success"]


def test_same_seed_same_bytes(bowl_demos):
    _, out, _, _ = bowl_demos
    for name in ("demo_000.mcap", "demo_001.mcap"):
        assert (out / "a" / name).read_bytes() == (out / "b" / name).read_bytes()


def test_bad_demo_files_are_clear_errors(bowl_demos, tmp_path):
    _, out, _, _ = bowl_demos
    truncated = tmp_path / "demo_000.mcap"
    truncated.write_bytes((out / "a" / "demo_000.mcap").read_bytes()[:5000])
    with pytest.raises(RndfError, match="not a readable MCAP"):
        read_demo(truncated)
    with pytest.raises(RndfError, match="does not exist"):
        read_demo(tmp_path / "missing.mcap")
    with pytest.raises(RndfError, match="no demos"):
        read_demos(tmp_path / "empty")
    with pytest.raises(RndfError, match="another task"):
        read_demos(out / "a", task="mug_on_rack")
