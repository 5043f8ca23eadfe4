"""train(cfg) end to end on a tiny dataset: release file, provenance, resume after a stop."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rndf.data.ndf_samples import make_ndf_samples
from rndf.data.sdf_samples import make_sdf_samples
from rndf.errors import RndfError
from rndf.io import sha256_file
from rndf.models import load_ndf
from rndf.models.train import train
from tests.conftest import compose_config

SIZES = {"n_samples": 8, "n_val_samples": 4, "shard_size": 4, "n_points": 300, "n_query": 300,
         "image_width": 160, "image_height": 120}


@pytest.fixture(scope="module")
def ndf_data(tmp_path_factory, objects_dir, quick_cfg, scene_cfg):
    from omegaconf import OmegaConf

    root = tmp_path_factory.mktemp("ndf")
    make_sdf_samples("mug", objects_dir, root / "sdf", 4000, 0.5, (0.005, 0.02), seed=0)
    rand = OmegaConf.to_container(quick_cfg.ndf_data, resolve=True)
    rand.pop("out_dir")
    make_ndf_samples("mug", objects_dir, root / "sdf", root / "ndf", scene_cfg, rand, SIZES, seed=0)
    return root / "ndf" / "mug"


def _cfg(tmp_path, data_dir, max_steps, extra=()):
    return compose_config("train_ndf", [
        "category=mug", "profile=quick", "model=tiny", f"data_dir={data_dir}",
        f"run_dir={tmp_path}/run", f"release_path={tmp_path}/ndf_mug.ckpt",
        f"profile.train_ndf.max_steps={max_steps}", "profile.train_ndf.checkpoint_every=5",
        "train_steps_scale.mug=1.0", *extra])


def test_canonical_targets_put_the_solid_in_the_unit_box(ndf_data, objects_dir):
    from rndf.data.ndf_dataset import NDFShards
    from rndf.io import load_npz

    ds = NDFShards(ndf_data, "train", 300, 300, objects_dir=objects_dir / "mug", symmetry="none")
    # the object frame: up and heading are the pose's z and x columns, the centre inside the cloud's box
    pose = load_npz(ndf_data / "train_0000.npz")["pose"][0]
    assert np.allclose(ds.frame[0][:, 0], pose[:3, 2], atol=1e-6)
    assert np.allclose(ds.frame[0][:, 1], pose[:3, 0], atol=1e-6)
    pts = ds.points[0]
    assert (ds.frame[0][:, 2] > pts.min(0) - 0.03).all() and (ds.frame[0][:, 2] < pts.max(0) + 0.03).all()
    inside = ds.sdf < 0
    assert inside.sum() > 50
    assert abs(ds.canonical[inside]).max() <= 1.0 + 1e-3
    assert abs(ds.canonical[~inside]).max() > 1.2   # queries also reach beyond the object
    axial = NDFShards(ndf_data, "train", 300, 300, objects_dir=objects_dir / "mug", symmetry="axial")
    assert (axial.canonical[..., 2] == 0).all() and (axial.canonical[..., 0] >= 0).all()
    assert abs(axial.canonical[..., 1] - ds.canonical[..., 2]).max() < 1e-6


def test_box_long_names_the_longer_horizontal_side_x(ndf_data, objects_dir, tmp_path):
    import json

    from rndf.data.ndf_dataset import NDFShards, geometric_axes
    from rndf.io import load_npz

    half = np.array([[0.10, 0.20, 0.05], [0.30, 0.10, 0.05]])
    assert geometric_axes(half, "box_long").tolist() == [[1, 0, 2], [0, 1, 2]]
    assert geometric_axes(half, "box").tolist() == [[0, 1, 2], [0, 1, 2]]
    # the mugs made wider in y than in x: box_long swaps their first two targets and heads along y
    wide = tmp_path / "objects"
    wide.mkdir()
    for meta in (objects_dir / "mug").glob("mug_*.json"):
        m = json.loads(meta.read_text())
        (lo, hi), c = m["bounds"], np.mean(m["bounds"], 0)
        hx, hy = (hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2
        m["bounds"] = [[c[0] - hx, c[1] - 3 * hx, lo[2]], [c[0] + hx, c[1] + 3 * hx, hi[2]]]
        assert 3 * hx > hy
        (wide / meta.name).write_text(json.dumps(m))
    box = NDFShards(ndf_data, "train", 300, 300, objects_dir=wide, symmetry="box")
    long = NDFShards(ndf_data, "train", 300, 300, objects_dir=wide, symmetry="box_long")
    assert np.array_equal(long.canonical, box.canonical[..., [1, 0, 2]])
    pose = load_npz(ndf_data / "train_0000.npz")["pose"][0]
    assert np.allclose(box.frame[0][:, 1], pose[:3, 0], atol=1e-6)
    assert np.allclose(long.frame[0][:, 1], pose[:3, 1], atol=1e-6)
    assert np.array_equal(long.frame[..., [0, 2]], box.frame[..., [0, 2]])


def test_canonical_and_frame_losses_train_heads_and_need_the_objects(tmp_path, ndf_data, objects_dir):
    from rndf.errors import RndfError

    extra = ["model.canonical_head=true", "model.pooling=attention",
             "profile.train_ndf.canonical_weight=0.5", f"objects.out_dir={objects_dir}"]
    frame = ["model.frame_head=true", "profile.train_ndf.frame_weight=1.0"]
    metrics = train(_cfg(tmp_path, ndf_data, 4, [*extra, *frame]))
    assert metrics["val/canonical_err"] > 0 and metrics["val/frame_err"] > 0
    ndf = load_ndf(tmp_path / "ndf_mug.ckpt")
    assert ndf.cfg.canonical_head and ndf.cfg.frame_head and ndf.cfg.pooling == "attention"
    with pytest.raises(RndfError, match="frame_head=true"):
        train(_cfg(tmp_path / "d", ndf_data, 2, [*extra, frame[1]]))
    with pytest.raises(RndfError, match="canonical_head=true"):
        train(_cfg(tmp_path / "b", ndf_data, 2, extra[1:]))
    with pytest.raises(RndfError, match="does not exist"):
        train(_cfg(tmp_path / "c", ndf_data, 2, [*extra[:3], f"objects.out_dir={tmp_path}/none"]))


def test_part_targets_are_offsets_to_the_frames_in_each_samples_pose(ndf_data, objects_dir):
    from rndf.data.ndf_dataset import NDFShards
    from rndf.errors import RndfError

    ds = NDFShards(ndf_data, "train", 300, 300, objects_dir=objects_dir / "mug", symmetry="none",
                   part_frames=["bottom", "rim"])
    for i in range(len(ds)):
        _, query, sdf, _, _, offset = ds[i]
        assert offset.shape == (300, 2, 3)
        assert torch.allclose(query[:, None, :] + offset, torch.from_numpy(ds.parts[i]).float()[None].expand(300, -1, -1),
                              atol=1e-6)
        dist = offset.norm(dim=-1)
        # the bottom frame lies on the mug's surface, and an SDF is 1-Lipschitz: no query is closer
        # to it than to the surface, and some query is about as close to both (a frame placed
        # without the sample's pose breaks one or the other; the rim below checks the scaling)
        slack = dist[:, 0] - sdf.abs()
        assert slack.min() > -2e-3
        assert slack.min() < 5e-3
        # the rim frame: on the axis at the top, so the surface reaches it in height along bottom -> rim
        bottom, rim = torch.from_numpy(ds.parts[i])
        up = (rim - bottom) / (rim - bottom).norm()
        height = ((query[sdf.abs() < 2e-3] - bottom) @ up).max()
        assert abs(height - (rim - bottom).norm()) < 3e-3
    with pytest.raises(RndfError, match="no frame spout"):
        NDFShards(ndf_data, "train", 300, 300, objects_dir=objects_dir / "mug", symmetry="none",
                  part_frames=["rim", "spout"])


def test_part_head_trains_and_grows_on_a_checkpoint_without_it(tmp_path, ndf_data, objects_dir):
    from rndf.errors import RndfError
    from rndf.models.checkpoint import read_checkpoint

    aids = ["model.canonical_head=true", "profile.train_ndf.canonical_weight=0.5", f"objects.out_dir={objects_dir}"]
    train(_cfg(tmp_path / "base", ndf_data, 3, aids))
    start = tmp_path / "base" / "ndf_mug.ckpt"
    part = ["+model.part_head=3", "+model.part_descriptor_weight=30.0", "+profile.train_ndf.part_weight=1.0"]
    # zero steps: the trunk is the start's exactly and the new head is there, fresh
    grown = train(_cfg(tmp_path / "grown", ndf_data, 0, [*aids, *part, f"init_from={start}"]))
    assert grown["steps"] == 0
    a, b = read_checkpoint(start)["state_dict"], read_checkpoint(tmp_path / "grown" / "ndf_mug.ckpt")["state_dict"]
    assert set(b) - set(a) == {"decoder.part.weight", "decoder.part.bias"}
    assert all(torch.equal(a[k], b[k]) for k in a)
    metrics = train(_cfg(tmp_path / "part", ndf_data, 4, [*aids, *part, f"init_from={start}"]))
    assert metrics["val/part_err"] > 0
    ndf = load_ndf(tmp_path / "part" / "ndf_mug.ckpt")
    assert ndf.cfg.part_head == 3 and ndf.descriptor_dim == ndf.decoder.descriptor_dim + 3
    with pytest.raises(RndfError, match="part_head = the number of part_frames.mug"):
        train(_cfg(tmp_path / "two", ndf_data, 2, [*aids, "+model.part_head=2", part[2]]))
    with pytest.raises(RndfError, match="train it"):
        train(_cfg(tmp_path / "untrained", ndf_data, 2, [*aids, *part[:2]]))
    # the offset head grows the same way, and trains
    offset = [*part, "+model.part_offset=true"]
    grown = train(_cfg(tmp_path / "offset", ndf_data, 3, [*aids, *offset, f"init_from={start}"]))
    assert grown["val/part_err"] > 0
    b = read_checkpoint(tmp_path / "offset" / "ndf_mug.ckpt")["state_dict"]
    assert set(b) - set(a) == {"decoder.part.weight", "decoder.part.bias", "decoder.part_basis.weight"}
    assert load_ndf(tmp_path / "offset" / "ndf_mug.ckpt").cfg.part_offset
    assert b["decoder.part.weight"].abs().sum() > 0   # zero at the start: the offset loss trained it
    # the head's weight in the descriptor is read at inference only: another weight trains the same weights
    # (conf/release_phases.yaml relies on it: the release mug, trained at 30, says 10)
    reweighted = [part[0], "+model.part_descriptor_weight=10.0", part[2], "+model.part_offset=true"]
    train(_cfg(tmp_path / "offset10", ndf_data, 3, [*aids, *reweighted, f"init_from={start}"]))
    b10 = read_checkpoint(tmp_path / "offset10" / "ndf_mug.ckpt")
    assert b10["model_config"]["part_descriptor_weight"] == 10.0
    assert set(b10["state_dict"]) == set(b) and all(torch.equal(b[k], b10["state_dict"][k]) for k in b)
    # and replaces a distance head: its layer starts fresh, the trunk loads exactly
    train(_cfg(tmp_path / "swap", ndf_data, 0, [*aids, *offset, f"init_from={tmp_path / 'part' / 'ndf_mug.ckpt'}"]))
    c = read_checkpoint(tmp_path / "swap" / "ndf_mug.ckpt")["state_dict"]
    assert c["decoder.part.weight"].shape == b["decoder.part.weight"].shape and not c["decoder.part.weight"].any()
    d = read_checkpoint(tmp_path / "part" / "ndf_mug.ckpt")["state_dict"]
    assert all(torch.equal(d[k], c[k]) for k in d if not k.startswith("decoder.part."))
    # the other way round is not a fine-tune: a checkpoint's head cannot be dropped
    with pytest.raises(RndfError, match="another model config"):
        train(_cfg(tmp_path / "drop", ndf_data, 2, [*aids, f"init_from={tmp_path / 'part' / 'ndf_mug.ckpt'}"]))


def test_train_writes_a_small_auditable_release_and_resumes(tmp_path, ndf_data):
    first = train(_cfg(tmp_path, ndf_data, 10))
    assert first["steps"] == 10
    release = tmp_path / "ndf_mug.ckpt"
    assert release.stat().st_size < 10 * 2**20
    ndf = load_ndf(release, category="mug")
    assert ndf.metadata["data_manifest_sha256"] == sha256_file(ndf_data / "manifest.json")
    assert ndf.metadata["config"]["model"]["encoder_width"] == 16
    assert len(ndf.metadata["provenance"]["git_rev"]) in (7, 40) or \
        ndf.metadata["provenance"]["git_rev"] == "unknown"
    # a later run with a larger budget continues from the last checkpoint, not from scratch
    second = train(_cfg(tmp_path, ndf_data, 16))
    assert second["steps"] == 16
    # training time accumulates across the resume, and the release-format snapshot loads
    assert second["train_minutes"] > first["train_minutes"] > 0
    snapshot = load_ndf(tmp_path / "run" / "snapshots" / "ndf_step000015.ckpt", category="mug")
    assert snapshot.metadata["metrics"]["step"] == 15
    import csv

    rows = list(csv.DictReader(open(tmp_path / "run" / "logs" / "version_1" / "metrics.csv")))
    steps = [int(r["step"]) for r in rows if r.get("train/loss")]
    assert steps and min(steps) >= 10, f"the resumed run logged steps {steps}"
    assert any(r.get("lr-Adam") for r in rows), "the learning rate is logged per step"
    latents = ndf.encode(torch.randn(2, 200, 3) * 0.05).latent
    assert (latents[0] - latents[1]).norm() > 0, "trained latents of different clouds differ"
    # a category's train_steps_scale lengthens its run (and its time cap) by that factor
    third = train(_cfg(tmp_path, ndf_data, 16, ["train_steps_scale.mug=1.5"]))
    assert third["steps"] == 24
    # a run of another training config does not resume this one (a sweep's next job, say)
    with pytest.raises(RndfError, match=r"holds a run of another config \(differs in trained_with.train_ndf.lr\)"):
        train(_cfg(tmp_path, ndf_data, 30, ["profile.train_ndf.lr=0.01"]))


def test_a_category_without_its_training_length_or_part_frames_is_a_clear_error(tmp_path, ndf_data):
    from rndf.models.train import canonical_symmetry

    with pytest.raises(RndfError, match=r"^train_steps_scale has no entry for 'mug': give the category one in "
                                        r"conf/config.yaml \(docs/extending.md\)$"):
        train(_cfg(tmp_path, ndf_data, 2, ["~train_steps_scale.mug"]))
    with pytest.raises(RndfError, match=r"^part_frames has no entry for 'mug'"):
        train(_cfg(tmp_path, ndf_data, 2, ["~part_frames.mug", "+model.part_head=3",
                                           "+profile.train_ndf.part_weight=1.0"]))
    # a category may leave its canonical symmetry out (docs/extending.md)
    assert canonical_symmetry(_cfg(tmp_path, ndf_data, 2, ["~canonical_symmetry.mug"]), "mug") == "none"


def test_plane_cut_keeps_one_side_and_the_view_term_is_zero_only_for_equal_descriptors():
    from rndf.models.lit import descriptor_disagreement, plane_cut

    pts = torch.randn(3, 200, 3, dtype=torch.float64)
    cut = plane_cut(pts, 0.7, torch.Generator().manual_seed(0))
    assert cut.shape == (3, 140, 3)
    for full, part in zip(pts, cut):
        assert (full[:, None] == part[None]).all(-1).any(-1).sum() == 140   # a subset, no repeats
    # the kept points are the farthest along the cut's direction (the same generator, the same cut)
    g = torch.Generator().manual_seed(0)
    direction = torch.nn.functional.normalize(torch.randn(3, 3, generator=g), dim=-1).to(pts)
    along = ((pts - pts.mean(1, keepdim=True)) * direction[:, None]).sum(-1)
    threshold = along.sort(dim=1, descending=True).values[:, 139]
    cut_along = ((cut - pts.mean(1, keepdim=True)) * direction[:, None]).sum(-1)
    assert (cut_along >= threshold[:, None] - 1e-12).all()
    torch.manual_seed(0)
    acts = [torch.randn(2, 50, 4), torch.randn(2, 50, 6)]
    assert descriptor_disagreement(acts, acts).abs() < 1e-12
    other = [a + 0.3 * torch.randn_like(a) for a in acts]
    moved = descriptor_disagreement(acts, other)
    assert 0.02 < moved < 0.5        # a small move of each query, against the spread between queries
    # a common component swamping every descriptor makes them all alike: the absolute distance
    # falls ~100x, the relative one does not (the trivial minimum the term must not have)
    offset = [a + 30.0 for a in acts], [a + 30.0 for a in other]
    absolute = lambda x, y: (torch.nn.functional.normalize(torch.cat(x, -1), dim=-1)
                             - torch.nn.functional.normalize(torch.cat(y, -1), dim=-1)).square().sum(-1).mean()
    assert absolute(*offset) < 0.01 * absolute(acts, other)
    assert 0.5 * moved < descriptor_disagreement(*offset) < 2 * moved


def test_view_term_trains_on_a_second_cut_view_and_init_from_fine_tunes(tmp_path, ndf_data):
    from rndf.errors import RndfError
    from rndf.models.checkpoint import read_checkpoint

    base = train(_cfg(tmp_path / "base", ndf_data, 4))
    start = tmp_path / "base" / "ndf_mug.ckpt"
    view = ["profile.train_ndf.view_weight=1.0", "profile.train_ndf.log_every=1", f"init_from={start}"]
    metrics = train(_cfg(tmp_path / "view", ndf_data, 4, view))
    assert metrics["val/view_disagreement"] > 0 and base["val/view_disagreement"] > 0
    assert metrics["init_from_sha256"] == sha256_file(start)
    import csv

    rows = list(csv.DictReader(open(tmp_path / "view" / "run" / "logs" / "version_0" / "metrics.csv")))
    assert any(r.get("train/view_disagreement") for r in rows), "the training step logs the view term"
    # zero training steps from init_from: the weights are the start's, exactly
    same = train(_cfg(tmp_path / "zero", ndf_data, 0, [f"init_from={start}"]))
    assert same["steps"] == 0
    a, b = read_checkpoint(start)["state_dict"], read_checkpoint(tmp_path / "zero" / "ndf_mug.ckpt")["state_dict"]
    assert all(torch.equal(a[k], b[k]) for k in a)
    payload = read_checkpoint(start)
    payload["category"] = "bowl"
    torch.save(payload, tmp_path / "bowl.ckpt")
    with pytest.raises(RndfError, match="for 'bowl', not 'mug'"):
        train(_cfg(tmp_path / "cat", ndf_data, 2, [f"init_from={tmp_path / 'bowl.ckpt'}"]))
    with pytest.raises(RndfError, match="another model config"):
        train(_cfg(tmp_path / "wide", ndf_data, 2, [f"init_from={start}", "model.encoder_width=8"]))
    # the fine-tuned file's lineage leads to its start, checked against the disk
    from rndf.lineage import MISMATCH, OK, walk

    def start_link():
        links = [c for c in walk(tmp_path / "view" / "ndf_mug.ckpt").children if c.path == str(start)]
        assert len(links) == 1 and links[0].kind == "checkpoint"
        return links[0]

    assert start_link().status == OK
    # steps and minutes counted from scratch: the start's and the fine-tuning's
    from rndf.models.checkpoint import training_totals

    view_meta = load_ndf(tmp_path / "view" / "ndf_mug.ckpt").metadata
    steps, minutes = training_totals(view_meta)
    assert steps == 8 and minutes > metrics["train_minutes"] > 0
    start.write_bytes(start.read_bytes() + b"\0")
    assert start_link().status == MISMATCH
    assert training_totals(view_meta)[0] == 8   # the changed start: the totals it recorded
    del view_meta["metrics"]["init_from_steps"]
    with pytest.raises(RndfError, match="missing or changed"):
        training_totals(view_meta)


def test_release_phases_chain_warm_restarts_and_fine_tunes_and_resume_finished(tmp_path, ndf_data):
    from omegaconf import OmegaConf

    from rndf.errors import RndfError
    from rndf.models.checkpoint import read_checkpoint, training_totals
    from rndf.models.phases import plan_phases, train_phases

    phases = [{"start": "scratch", "overrides": ["profile.train_ndf.max_steps=4"]},
              {"start": "resume", "overrides": ["profile.train_ndf.max_steps=6"]},
              {"start": "init_from", "overrides": ["profile.train_ndf.max_steps=5",
                                                   "profile.train_ndf.stop_at_step=3",
                                                   "profile.train_ndf.lr=0.0005"]}]
    cfg = _cfg(tmp_path, ndf_data, 99, ["recipe=release"])
    cfg.phases = phases
    metrics = train_phases(cfg)
    release = tmp_path / "ndf_mug.ckpt"
    first, second = (tmp_path / "run" / f"phase_{i}" / "ndf_mug.ckpt" for i in (0, 1))
    # the warm restart continues the first phase's run: its steps count on from 4
    assert read_checkpoint(first)["metrics"]["steps"] == 4
    assert read_checkpoint(second)["metrics"]["steps"] == 6
    # the fine-tune starts from the second phase's file and stops at its stop_at_step, short of its 5
    assert metrics["steps"] == 3 and metrics["init_from_sha256"] == sha256_file(second)
    final = read_checkpoint(release)
    assert final["config"]["init_from"] == str(second)
    assert final["config"]["profile"]["train_ndf"]["lr"] == 0.0005
    assert training_totals(final)[0] == 9
    # run again: every phase is done, nothing trains, the files stay as they were
    before = {p: p.read_bytes() for p in (first, second, release)}
    again = train_phases(cfg)
    assert again["steps"] == 3 and all(p.read_bytes() == b for p, b in before.items())
    # nor when what does not change the weights changes: another category's recipe, the time cap
    cfg.release_phases.bowl, cfg.phase_max_minutes = [], 300
    assert train_phases(cfg)["steps"] == 3 and all(p.read_bytes() == b for p, b in before.items())
    # a changed phase trains again from the phase it changed
    cfg.phases[2]["overrides"][1] = "profile.train_ndf.stop_at_step=2"
    assert train_phases(cfg)["steps"] == 2 and first.read_bytes() == before[first]
    assert second.read_bytes() == before[second]
    # a phase killed before its file was written continues from its Lightning checkpoint
    release.unlink()
    resumed = train_phases(cfg)
    assert resumed["steps"] == 2
    assert (tmp_path / "run" / "phase_2" / "logs" / "version_1").is_dir(), "the killed phase's run went on"
    # the fine-tuning start moved under models/ (a promoted release keeps its start there): lineage finds it
    from rndf.lineage import OK, walk

    (tmp_path / "models").mkdir()
    second.rename(tmp_path / "models" / "start.ckpt")
    starts = [c for c in walk(release, root=tmp_path).children if c.kind == "checkpoint"]
    assert [(c.path, c.status) for c in starts] == [("models/start.ckpt", OK)]
    bad = OmegaConf.create(OmegaConf.to_container(cfg))
    bad.phases = [{"start": "resume", "overrides": []}]
    with pytest.raises(RndfError, match=r"release_phases.mug\[0\]"):
        plan_phases(bad)
    bad.phases = []
    with pytest.raises(RndfError, match="recipe=single"):
        plan_phases(bad)
    bad.phases = [{"start": "scratch", "overrides": ["profile.train_ndf.warmup_step=1"]}]
    with pytest.raises(RndfError, match="no setting 'profile.train_ndf.warmup_step'"):
        plan_phases(bad)


@pytest.mark.slow
def test_two_processes_train_one_model_with_ddp_on_the_cpu(tmp_path, ndf_data):
    """trainer.devices=2 on the CPU: Lightning's DDP starts the stage's command a second time (gloo);
    the two processes train one model for the steps asked and one of them writes the release."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "pipelines.train_ndf", "category=mug", "profile=quick", "model=tiny",
           f"data_dir={ndf_data}", f"run_dir={tmp_path}/run", f"release_path={tmp_path}/ndf_mug.ckpt",
           "profile.train_ndf.max_steps=4", "train_steps_scale.mug=1.0", "threads=1", "progress_bar=false",
           "trainer.accelerator=cpu", "trainer.devices=2", f"hydra.run.dir={tmp_path}/hydra"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    ndf = load_ndf(tmp_path / "ndf_mug.ckpt", category="mug")
    assert ndf.metadata["metrics"]["steps"] == 4 and ndf.metadata["config"]["trainer"]["devices"] == 2
    with pytest.raises(RndfError, match="trainer.strategy=fsdp: use one of auto, ddp"):
        train(_cfg(tmp_path / "bad", ndf_data, 4, ["trainer.strategy=fsdp"]))
