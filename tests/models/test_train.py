"""train(cfg) end to end on a tiny dataset: release file, provenance, resume after a stop."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from rndf.config_store import to_plain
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
    root = tmp_path_factory.mktemp("ndf")
    make_sdf_samples("mug", objects_dir, root / "sdf", 4000, 0.5, (0.005, 0.02), seed=0)
    rand = to_plain(quick_cfg.ndf_data)
    rand.pop("out_dir")
    make_ndf_samples("mug", objects_dir, root / "sdf", root / "ndf", scene_cfg, rand, SIZES, seed=0)
    return root / "ndf" / "mug"


def _cfg(tmp_path, data_dir, max_steps, extra=()):
    return compose_config("train_ndf", [
        "category=mug", "profile=quick", "model=tiny", f"data_dir={data_dir}",
        f"run_dir={tmp_path}/run", f"release_path={tmp_path}/ndf_mug.ckpt",
        f"profile.train_ndf.max_steps={max_steps}", "profile.train_ndf.checkpoint_every=5",
        "ndf=label_free", *extra])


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
    part = ["model.part_head=3", "model.part_descriptor_weight=30.0", "profile.train_ndf.part_weight=1.0"]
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
    with pytest.raises(RndfError, match=r"part_head = the number of category.part_frames \(3"):
        train(_cfg(tmp_path / "two", ndf_data, 2, [*aids, "model.part_head=2", part[2]]))
    with pytest.raises(RndfError, match="train it"):
        train(_cfg(tmp_path / "untrained", ndf_data, 2, [*aids, *part[:2]]))
    # the offset head grows the same way, and trains
    offset = [*part, "model.part_offset=true"]
    grown = train(_cfg(tmp_path / "offset", ndf_data, 3, [*aids, *offset, f"init_from={start}"]))
    assert grown["val/part_err"] > 0
    b = read_checkpoint(tmp_path / "offset" / "ndf_mug.ckpt")["state_dict"]
    assert set(b) - set(a) == {"decoder.part.weight", "decoder.part.bias", "decoder.part_basis.weight"}
    assert load_ndf(tmp_path / "offset" / "ndf_mug.ckpt").cfg.part_offset
    assert b["decoder.part.weight"].abs().sum() > 0   # zero at the start: the offset loss trained it
    # the head's weight in the descriptor is read at inference only: another weight trains the same weights
    reweighted = [part[0], "model.part_descriptor_weight=10.0", part[2], "model.part_offset=true"]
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
    # beside the release: both parts of the run as one curve, one row per step
    curve = list(csv.DictReader(open(tmp_path / "ndf_mug.train.csv")))
    curve_steps = [int(r["step"]) for r in curve]
    assert curve_steps == sorted(set(curve_steps)) and min(curve_steps) < 10 <= max(curve_steps)
    assert any(r["lr-Adam"] and r["train/loss"] for r in curve), "lr and loss of a step in one row"
    latents = ndf.encode(torch.randn(2, 200, 3) * 0.05).latent
    assert (latents[0] - latents[1]).norm() > 0, "trained latents of different clouds differ"
    # a longer schedule resumes the same run (a warm restart to a longer cosine)
    third = train(_cfg(tmp_path, ndf_data, 24))
    assert third["steps"] == 24
    # a run of another training config does not resume this one (a sweep's next job, say)
    with pytest.raises(RndfError, match=r"holds a run of another config \(differs in trained_with.train_ndf.lr\)"):
        train(_cfg(tmp_path, ndf_data, 30, ["profile.train_ndf.lr=0.01"]))


def test_each_category_declares_its_release_ndf_and_the_label_free_one_needs_no_frames():
    """`train_ndf category=<c>` composes conf/ndf/<c>.yaml: a part head of the category's frames
    for mug and container, none elsewhere; ndf=label_free turns the head off for any category."""
    from rndf import CATEGORIES

    heads = {"mug": 3, "container": 1}
    for c in CATEGORIES:
        cfg = compose_config("train_ndf", [f"category={c}"])
        assert cfg.model.part_head == heads.get(c, 0), c
        assert (cfg.profile.train_ndf.part_weight > 0) == (c in heads), c
        if c in heads:
            assert len(cfg.category.part_frames) == cfg.model.part_head and cfg.model.part_offset
        free = compose_config("train_ndf", [f"category={c}", "ndf=label_free"])
        assert free.model.part_head == 0 and free.model.part_descriptor_weight == 0
        assert free.profile.train_ndf.part_weight == 0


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


@pytest.mark.slow
def test_two_processes_train_one_model_with_ddp_on_the_cpu(tmp_path, ndf_data):
    """trainer.devices=2 on the CPU: Lightning's DDP starts the stage's command a second time (gloo);
    the two processes train one model for the steps asked and one of them writes the release."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "pipelines.train_ndf", "category=mug", "profile=quick", "model=tiny",
           f"data_dir={ndf_data}", f"run_dir={tmp_path}/run", f"release_path={tmp_path}/ndf_mug.ckpt",
           "profile.train_ndf.max_steps=4", "ndf=label_free", "threads=1", "progress_bar=false",
           "trainer.accelerator=cpu", "trainer.devices=2", f"hydra.run.dir={tmp_path}/hydra"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    ndf = load_ndf(tmp_path / "ndf_mug.ckpt", category="mug")
    assert ndf.metadata["metrics"]["steps"] == 4 and ndf.metadata["config"]["trainer"]["devices"] == 2
    with pytest.raises(RndfError, match="trainer.strategy=fsdp: use one of auto, ddp"):
        train(_cfg(tmp_path / "bad", ndf_data, 4, ["trainer.strategy=fsdp"]))


def test_a_run_resumes_on_data_regenerated_from_its_config_not_on_other_data(tmp_path, ndf_data):
    """Another machine regenerates the NDF data from the same config with other float bytes: a run
    resumes there (across sessions) and records both hashes; data of another config is refused."""
    import json
    import shutil

    data = tmp_path / "data"
    shutil.copytree(ndf_data, data)
    assert train(_cfg(tmp_path, data, 4))["steps"] == 4
    manifest = json.loads((data / "manifest.json").read_text())
    manifest["content_sha256"] = "0" * 64     # the same config, other bytes
    (data / "manifest.json").write_text(json.dumps(manifest))
    assert train(_cfg(tmp_path, data, 6))["steps"] == 6
    stamp = json.loads((tmp_path / "run" / "run.json").read_text())
    assert len(stamp["data_manifest_sha256"]) == 2
    manifest["seed"] = 7
    (data / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(RndfError, match=r"another config \(differs in data.seed\)"):
        train(_cfg(tmp_path, data, 8))


def test_a_run_interrupted_mid_epoch_resumes_to_the_same_weights_as_one_uninterrupted(tmp_path, ndf_data,
                                                                                      monkeypatch):
    """A run killed after a mid-epoch checkpoint and resumed trains on the batches, in the order
    and with the random draws, of the run that was never stopped: the same weights, bit for bit."""
    from rndf.data.ndf_dataset import NDFShards
    from rndf.models import train as train_module

    extra = ["profile.train_ndf.consistency_weight=0.1", "profile.train_ndf.view_weight=0.1",
             "profile.train_ndf.checkpoint_every=3"]
    batches = len(NDFShards(ndf_data, "train", 256, 256)) // 4
    assert 3 % batches != 0, "the checkpoint at step 3 should fall inside an epoch"
    train(_cfg(tmp_path / "whole", ndf_data, 9, extra))

    class Killed(Exception):
        pass

    real = train_module._ReleaseSnapshots.on_train_batch_end

    def kill_at_step_5(self, trainer, *args):
        real(self, trainer, *args)
        if trainer.global_step == 5:
            raise Killed

    monkeypatch.setattr(train_module._ReleaseSnapshots, "on_train_batch_end", kill_at_step_5)
    with pytest.raises(Killed):
        train(_cfg(tmp_path / "split", ndf_data, 9, extra))
    monkeypatch.undo()
    last = torch.load(tmp_path / "split" / "run" / "checkpoints" / "last.ckpt", weights_only=False)
    assert last["global_step"] == 3
    assert train(_cfg(tmp_path / "split", ndf_data, 9, extra))["steps"] == 9
    whole = load_ndf(tmp_path / "whole" / "ndf_mug.ckpt", category="mug").state_dict()
    split = load_ndf(tmp_path / "split" / "ndf_mug.ckpt", category="mug").state_dict()
    assert whole.keys() == split.keys()
    assert all(torch.equal(whole[k], split[k]) for k in whole), "the resumed run trained other weights"


def test_a_run_stopped_at_max_steps_mid_epoch_goes_on_alike_killed_or_not(tmp_path, ndf_data, monkeypatch):
    """A run that stopped at its max_steps in the middle of an epoch and goes on with a longer
    schedule (a warm restart) trains the same weights whether that second part is killed after a
    checkpoint and resumed or not: the sampler yields the batches Lightning still runs."""
    from rndf.models import train as train_module

    extra = ["profile.train_ndf.checkpoint_every=3"]
    for run in ("whole", "split"):
        assert train(_cfg(tmp_path / run, ndf_data, 5, extra))["steps"] == 5      # 5 of 2-batch epochs: mid-epoch

    class Killed(Exception):
        pass

    real = train_module._ReleaseSnapshots.on_train_batch_end

    def kill_at_step_10(self, trainer, *args):     # after the step-9 checkpoint, mid-epoch as Lightning counts
        real(self, trainer, *args)
        if trainer.global_step == 10:
            raise Killed

    assert train(_cfg(tmp_path / "whole", ndf_data, 11, extra))["steps"] == 11
    monkeypatch.setattr(train_module._ReleaseSnapshots, "on_train_batch_end", kill_at_step_10)
    with pytest.raises(Killed):
        train(_cfg(tmp_path / "split", ndf_data, 11, extra))
    monkeypatch.undo()
    assert train(_cfg(tmp_path / "split", ndf_data, 11, extra))["steps"] == 11
    whole = load_ndf(tmp_path / "whole" / "ndf_mug.ckpt", category="mug").state_dict()
    split = load_ndf(tmp_path / "split" / "ndf_mug.ckpt", category="mug").state_dict()
    assert all(torch.equal(whole[k], split[k]) for k in whole), "the resumed run trained other weights"
