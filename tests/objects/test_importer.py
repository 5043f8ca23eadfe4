"""User meshes: normalised, repaired when open, decomposed, and bad input refused clearly."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from rndf.errors import ConfigError, MeshError
from rndf.geometry import make_pose
from rndf.objects.generators import generate
from rndf.objects.importer import import_directory
from rndf.objects.instance import list_instances
from rndf.objects.meshio import load_mesh, manifold_arrays
from rndf.sdf import signed_distance
from rndf.sim import Scene

FAST_COACD = {"threshold": 0.1, "max_convex_hull": 16, "resolution": 500, "mcts_iterations": 40,
              "mcts_nodes": 10}


def _open_cup_file(path):
    cyl = trimesh.creation.cylinder(radius=4.0, height=10.0, sections=40)   # centimetres
    cyl.apply_translation((0, 0, 5.0))
    cup = trimesh.Trimesh(cyl.vertices, cyl.faces[cyl.face_normals[:, 2] < 0.5])
    cup.export(path)


def test_open_single_sided_cup_is_repaired_with_correct_signs_and_usable_collision(tmp_path, scene_cfg):
    src = tmp_path / "src"
    src.mkdir()
    _open_cup_file(src / "cup.stl")
    import_directory("bowl", src, tmp_path / "out", up_axis="z", mesh_scale=0.01, coacd_cfg=FAST_COACD,
                     test_fraction=0.0)
    (inst,) = list_instances(tmp_path / "out" / "bowl")
    assert inst.meta["params"]["repaired"] is True
    mesh = load_mesh(inst.visual_path)
    assert mesh.is_watertight and mesh.volume > 0
    assert np.isclose(np.ptp(mesh.vertices[:, 2]), 0.1 + 0.003, atol=0.002)
    free = np.array([[0, 0, 0.03], [0, 0, 0.07], [0.015, 0.015, 0.05], [0.1, 0, 0.05], [0, 0, -0.05]])
    assert np.all(signed_distance(mesh.vertices, mesh.faces, free) > 0.002)
    # the collision shape holds a ball dropped into the cup
    with Scene(scene_cfg) as scene:
        top = scene.table_top
        scene.add_object(inst, make_pose(translation=(0.5, 0.0, top)), fixed=True)
        import pybullet as p

        col = p.createCollisionShape(p.GEOM_SPHERE, radius=0.01, physicsClientId=scene.client)
        b = p.createMultiBody(0.02, col, -1, [0.5, 0.0, top + 0.15], physicsClientId=scene.client)
        scene.step(600)
        pos = np.array(p.getBasePositionAndOrientation(b, physicsClientId=scene.client)[0])
        assert np.linalg.norm(pos[:2] - [0.5, 0.0]) < 0.04, "ball left the cup"
        assert top < pos[2] < top + 0.03, f"ball not resting on the cup floor: z={pos[2] - top:.3f}"


def test_y_up_centimetre_mug_is_normalised_and_keeps_its_handle(tmp_path, ranges):
    shape = generate("mug", ranges["mug"], np.random.default_rng(3))
    v, f = manifold_arrays(shape.visual)
    z_to_y = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], float)
    src = tmp_path / "src"
    src.mkdir()
    trimesh.Trimesh((v @ z_to_y.T) * 100, f).export(src / "mug.obj")
    manifest = import_directory("mug", src, tmp_path / "out", up_axis="y",
                                height_range=(0.1, 0.1), coacd_cfg=FAST_COACD)
    assert manifest["counts"] == {"train": 1, "val": 0, "test": 0}
    (inst,) = list_instances(tmp_path / "out" / "mug")
    assert inst.meta["params"]["repaired"] is False
    mesh = load_mesh(inst.visual_path)
    assert np.isclose(mesh.vertices[:, 2].min(), 0, atol=1e-6)
    assert np.isclose(np.ptp(mesh.vertices[:, 2]), 0.1, atol=1e-4)
    # the handle frame found by the heuristic matches the generator's, after the same shift
    scale = 0.1 / np.ptp(v[:, 2])
    shift = -(v[:, :2].min(0) + v[:, :2].max(0)) / 2 * scale
    expected = shape.frames["handle"].origin * scale + np.append(shift, 0)
    origin, axis = inst.frame("handle")
    assert np.linalg.norm(origin[[0, 2]] - expected[[0, 2]]) < 0.01
    assert abs(abs(axis[1]) - 1) < 1e-6
    assert inst.meta["n_collision_parts"] >= 2


def test_auto_scale_keeps_a_true_size_in_its_unit_and_rescales_a_normalised_mesh():
    from rndf.errors import ConfigError
    from rndf.objects.importer import guess_unit, mesh_scale_for

    mug = (0.08, 0.12)
    assert guess_unit(6.0, mug) == "cm"                 # a 6 cm cup in centimetres: its true 6 cm
    assert guess_unit(95.0, mug) == "mm" and guess_unit(0.1, mug) == "m"
    assert guess_unit(3.2, mug) == "in"                  # 3.2 cm or 32 mm is no mug; 8.1 cm is
    assert guess_unit(0.45, mug) is None                 # a unit-box model: no unit gives a mug's height
    assert mesh_scale_for("auto", 6.0, 0.1, mug) == (0.01, "cm")
    assert mesh_scale_for("auto", 0.45, 0.1, mug) == (pytest.approx(0.1 / 0.45), "rescaled")
    assert mesh_scale_for(None, 6.0, 0.1, mug) == (pytest.approx(0.1 / 6.0), "rescaled")
    assert mesh_scale_for(0.02, 6.0, 0.1, mug) == (0.02, "given")
    with pytest.raises(ConfigError, match="mesh_scale must be a number .* auto or null, not 'inch'"):
        mesh_scale_for("inch", 6.0, 0.1, mug)


def test_duplicate_faces_are_cleaned_not_resurfaced(tmp_path):
    box = trimesh.creation.box(extents=(5, 4, 3))
    dup = trimesh.Trimesh(box.vertices, np.concatenate([box.faces, box.faces]), process=False)
    src = tmp_path / "src"
    src.mkdir()
    dup.export(src / "box.obj")
    import_directory("container", src, tmp_path / "out", mesh_scale=0.02, coacd_cfg=FAST_COACD)
    (inst,) = list_instances(tmp_path / "out" / "container")
    assert inst.meta["params"]["repaired"] is False
    assert np.isclose(inst.meta["volume"], 5 * 4 * 3 * 0.02**3, rtol=1e-6)


@pytest.mark.parametrize("content, message", [
    ("# nothing here\n", "holds no triangles"),
    ("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "degenerate"),
    ("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n", "NaN"),
])
def test_unusable_meshes_are_refused_and_nothing_is_written(tmp_path, content, message):
    src = tmp_path / "src"
    src.mkdir()
    (src / "bad.obj").write_text(content)
    with pytest.raises(MeshError, match=message) as err:
        import_directory("bowl", src, tmp_path / "out")
    assert "bad.obj" in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "out" / "bowl").exists()
    assert not [p for p in (tmp_path / "out").iterdir() if p.name != ".gitkeep"]


def test_the_importers_own_settings_are_the_ones_make_objects_imports_with():
    from omegaconf import OmegaConf

    from rndf.objects.importer import import_settings
    from tests.conftest import compose_config

    assert import_settings() == OmegaConf.to_container(compose_config("make_objects").objects["import"])


def test_directory_without_meshes_is_a_clear_error(tmp_path):
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "notes.txt").write_text("no meshes")
    with pytest.raises(MeshError, match="holds no meshes"):
        import_directory("mug", tmp_path / "src", tmp_path / "out")
    with pytest.raises(ConfigError, match="does not exist"):
        import_directory("mug", tmp_path / "nope", tmp_path / "out")


def test_rack_needs_its_frames_given(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    trimesh.creation.box(extents=(0.1, 0.1, 0.3)).export(src / "rack.obj")
    with pytest.raises(MeshError, match="rack.frames.json"):
        import_directory("rack", src, tmp_path / "out", mesh_scale=1.0, coacd_cfg=FAST_COACD)
    (src / "rack.frames.json").write_text(json.dumps({"frames": {
        "peg_base": {"origin": [0.05, 0, 0.15], "axis": [1, 0, 0]},
        "peg_tip": {"origin": [0.15, 0, 0.15], "axis": [1, 0, 0]}}}))
    import_directory("rack", src, tmp_path / "out", mesh_scale=1.0, coacd_cfg=FAST_COACD)
    (inst,) = list_instances(tmp_path / "out" / "rack")
    origin, _ = inst.frame("peg_tip")
    assert np.allclose(origin, [0.15, 0, 0.3]), "frames follow the mesh onto z = 0"


def test_a_lidded_mugs_handle_frame_is_in_the_handle_not_the_cup(tmp_path, ranges):
    """A closed cup (a lid, or an open rim the importer solidified) encloses its inside as the handle
    encloses its hole: the frame must still land in the hole, outside the cup's body."""
    from manifold3d import Manifold

    shape = generate("mug", ranges["mug"], np.random.default_rng(5))
    p = shape.params
    lid = Manifold.cylinder(0.004, p["radius_top"], p["radius_top"], 48).translate((0.0, 0.0, p["height"] - 0.004))
    v, f = manifold_arrays(shape.visual + lid)
    src = tmp_path / "src"
    src.mkdir()
    trimesh.Trimesh(v, f).export(src / "travel_mug.obj")
    coarse = {"threshold": 0.2, "max_convex_hull": 4, "resolution": 200, "mcts_iterations": 10}   # frames only
    import_directory("mug", src, tmp_path / "out", mesh_scale=1.0, coacd_cfg=coarse, test_fraction=0.0)
    (inst,) = list_instances(tmp_path / "out" / "mug")
    shift = -(v[:, :2].min(0) + v[:, :2].max(0)) / 2
    expected = shape.frames["handle"].origin + np.append(shift, 0)
    origin, axis = inst.frame("handle")
    assert np.linalg.norm(origin - expected) < 0.01, (origin, expected)
    assert abs(abs(axis[1]) - 1) < 1e-6


def test_an_import_is_cached_until_a_mesh_its_frames_or_a_setting_changes(tmp_path, monkeypatch):
    import rndf.objects.importer as importer

    src = tmp_path / "src"
    src.mkdir()
    trimesh.creation.box(extents=(5, 4, 3)).export(src / "box.obj")
    calls = []
    real = importer.import_directory
    monkeypatch.setattr(importer, "import_directory", lambda *a, **k: calls.append(1) or real(*a, **k))
    first = importer.cached_import("container", src, tmp_path / "cache", mesh_scale=0.02, coacd_cfg=FAST_COACD)
    assert importer.cached_import("container", src, tmp_path / "cache", mesh_scale=0.02, coacd_cfg=FAST_COACD) == first
    assert len(calls) == 1 and [i.name for i in list_instances(first)] == ["container_0000"]
    (src / "box.frames.json").write_text(json.dumps({"frames": {"floor": {"origin": [0, 0, -1], "axis": [0, 0, 1]}}}))
    second = importer.cached_import("container", src, tmp_path / "cache", mesh_scale=0.02, coacd_cfg=FAST_COACD)
    assert second != first and len(calls) == 2
    importer.cached_import("container", src, tmp_path / "cache", mesh_scale=0.03, coacd_cfg=FAST_COACD)
    assert len(calls) == 3
