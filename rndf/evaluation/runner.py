"""The evaluation run behind `pipelines.evaluate`: instances, the method's predictor, trials
(in this process or `eval.workers` processes), the resume log, provenance and the written files.

    metrics = evaluate(cfg)        # cfg: conf/evaluate.yaml composed (with a conf/method/ preset)

Writes `eval.out_dir`/metrics.json (the figures), trials.jsonl (one record per trial),
table.md and provenance.json (what made them: git revision, config and source hashes, every
input file's sha256, the resume key).
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from rndf.config_store import settings_of, to_plain
from rndf.evaluation.predictors import build_predictor
from rndf.evaluation.records import TrialRecord
from rndf.evaluation.trial_log import PARTIAL, record_line
from rndf.provenance import RUN_PROVENANCE


def evaluation_instances(cfg: DictConfig, role: str):
    """The `role`'s instances: procedural ones of eval.split, or the task's `mesh_dir` imported
    with the same loader."""
    from rndf.errors import RndfError
    from rndf.objects.importer import cached_import
    from rndf.objects.instance import list_instances

    side = cfg.task[role]
    category = side.category
    if side.get("mesh_dir"):    # a task's own file may leave mesh_dir out (TaskSpec needs only the category)
        cat_cfg = OmegaConf.load(Path(__file__).resolve().parents[2] / "conf" / "category" / f"{category}.yaml")
        imported = cached_import(category, side.mesh_dir, Path(cfg.data_root) / "imported",
                                 height_range=list(cat_cfg.import_height), mesh_scale=cfg.objects["import"].mesh_scale,
                                 val_fraction=0.0, test_fraction=1.0,
                                 coacd_cfg=OmegaConf.to_container(cfg.objects["import"].coacd),
                                 shell=float(cfg.objects["import"].shell))
        found = list_instances(imported)
    else:
        found = list_instances(Path(cfg.objects_dir) / category, cfg.eval.split)
    if not found:
        raise RndfError(f"no {category} instances to evaluate on")
    return found


def placer(cfg: DictConfig):
    """The final clearance step (`eval.clearance`), for every method but the oracle; None when off."""
    from rndf.evaluation.relational import clearance_placer

    step = settings_of("clearance", cfg.eval.clearance)
    if not step.enabled or cfg.eval.method == "oracle":
        return None
    return clearance_placer(step.settings())


def provenance(cfg: DictConfig, task, parents, children) -> dict:
    """Git revision, config hash and the sha256 of every file the method reads (lineage walks these),
    with the manifest of the directory each role's instances came from (procedural objects, or a
    `mesh_dir`'s import in the import cache)."""
    from rndf.io import sha256_file
    from rndf.provenance import config_hash, git_revision, source_hash

    inputs = []
    if cfg.eval.method in ("rndf", "rndf_ebm"):
        inputs += [cfg.eval.parent_checkpoint, cfg.eval.child_checkpoint, cfg.eval.targets]
    if cfg.eval.method in ("rndf", "rndf_ebm") and cfg.eval.local_registration.enabled:
        inputs.append(cfg.eval.local_registration.patches)
    if cfg.eval.method == "rndf_ebm":
        inputs.append(cfg.eval.ebm)
    elif cfg.eval.method == "patch_match":
        inputs += [str(p) for p in sorted(Path(cfg.eval.demos_dir).glob("demo_*.mcap"))]
    if cfg.eval.predictions_from:
        inputs.append(str(Path(cfg.eval.predictions_from) / "trials.jsonl"))
    for instances in (parents, children):
        inputs.append(str(instances[0].visual_path.parent / "manifest.json"))
    resolved = to_plain(cfg)
    return {**git_revision(), "config_sha256": config_hash(resolved), "source_sha256": source_hash(), "stage": "evaluate",
            "inputs": {p: sha256_file(p) for p in inputs if Path(p).is_file()}}


def _recording_for(cfg: DictConfig, task, out: Path, prov: dict):
    """Per-trial recorders when eval.record is on: Rerun trace and/or MCAP rollout."""
    from rndf.errors import RndfError
    from rndf.recording import RolloutWriter, TrialRecorder, TrialRecording

    formats = list(cfg.eval.record_formats)
    unknown = sorted(set(formats) - {"rrd", "mcap"})
    if unknown or not formats:
        raise RndfError(f"eval.record_formats must list rrd and/or mcap, not {formats}")
    flat = {k: v for k, v in prov.items() if k != "inputs"}
    flat.update({f"sha256:{p}": h for p, h in prov["inputs"].items()})

    def recording_for(i: int):
        name = f"{task.name}-{cfg.eval.method}-{cfg.eval.pose}-{i:04d}"
        rrd = mcap = None
        if "rrd" in formats:
            rrd = TrialRecorder(out / "recordings" / f"trial_{i:04d}.rrd", every=int(cfg.eval.record_every),
                                recording_id=name)
        if "mcap" in formats:
            trial = {"task": task.name, "method": cfg.eval.method, "pose": cfg.eval.pose, "trial": i,
                     "seed": cfg.eval.seed}
            mcap = RolloutWriter(out / "recordings" / f"trial_{i:04d}.mcap", trial, flat,
                                 every=int(cfg.eval.record_sim_every))
        return TrialRecording(rrd, mcap)
    return recording_for


def evaluate(cfg: DictConfig) -> dict:
    """Judge eval.n_trials trials (or the shard eval.trials) of eval.method on the task; the metrics
    (with their markdown table under "table")."""
    import torch

    from rndf.evaluation.relational import run_trials
    from rndf.tasks.success import CRITERIA
    from rndf.errors import RndfError
    from rndf.io import ensure_dir
    from rndf.objects.splits import reading_test_split
    from rndf.tasks.spec import TaskSpec

    workers = int(cfg.eval.workers)
    if workers < 1:
        raise RndfError(f"eval.workers={workers}: at least 1 process")
    if workers > 1 and cfg.eval.record:
        raise RndfError("eval.workers > 1 does not record trials (eval.record=true): record with eval.workers=1")
    torch.set_num_threads(int(cfg.eval.threads))
    task = TaskSpec.from_config(to_plain(cfg.task))
    from rndf.evaluation.observation import build_observer

    with reading_test_split("rndf.evaluation.runner"):   # the evaluation is the test split's one reader
        parents, children = evaluation_instances(cfg, "parent"), evaluation_instances(cfg, "child")
        observer = build_observer(cfg, task) if workers == 1 else None
    predict = build_predictor(cfg, task)
    from rndf.evaluation.execution import build_execution

    execute = build_execution(cfg, task)
    scene_cfg = to_plain(cfg.scene)
    out = ensure_dir(cfg.eval.out_dir)
    prov = provenance(cfg, task, parents, children)
    recorder_for = _recording_for(cfg, task, out, prov) if cfg.eval.record else None
    partial = out / PARTIAL
    key = resume_key(cfg, prov)
    # a recording run judges its trials again (a finished run's trials have no recordings to reuse)
    source = None if cfg.eval.record else prov["source_sha256"]
    done = judged_trials(out, key, source) if cfg.eval.resume else {}
    n_trials = int(cfg.eval.n_trials)
    indices = trial_indices(cfg.eval.get("trials"), n_trials)
    with open_partial(partial, key, done) as log, _trial_pool(cfg, workers, parents, children) as map_trials:
        def on_trial(rec: TrialRecord) -> None:
            log.write(record_line(rec))
            log.flush()
            missed = [c for c in CRITERIA if not rec.judged.criterion(c)]
            print(f"trial {rec.trial + 1}/{n_trials}: " + ("success" if rec.success else
                  f"failed ({rec.error or ', '.join(missed)})") + f", {rec.seconds:.1f} s", flush=True)

        records = run_trials(task, cfg.eval.pose, predict, parents, children, scene_cfg, n_trials,
                             int(cfg.eval.seed), on_trial=on_trial, recorder_for=recorder_for, done=done,
                             place=placer(cfg), map_trials=map_trials, indices=indices, observer=observer,
                             execute=execute)
    # what made the figures, beside them (so that `dvc metrics show` tables only figures)
    run_prov = {**prov, "resume_key": key, "objects_dir": str(cfg.objects_dir)}
    if cfg.eval.predictions_from:
        run_prov["localisations_from"] = str(cfg.eval.predictions_from)
    if cfg.eval.get("trials"):
        run_prov.update(trials=str(cfg.eval.trials), n_trials_of_run=n_trials)
    metrics = write_run(out, records, task.name, cfg.eval.pose, cfg.eval.method, int(cfg.eval.seed),
                        str(cfg.eval.split), sum(r.trial in done for r in records), run_prov)
    partial.unlink(missing_ok=True)
    return metrics


def trial_indices(spec, n_trials: int) -> list[int] | None:
    """`eval.trials`: None (every trial of eval.n_trials) or "START:END", the trials START..END-1
    (a shard: `python -m rndf.evaluation.shards` merges shards into the whole run)."""
    from rndf.errors import RndfError

    if spec is None or str(spec) == "":
        return None
    try:
        start, end = (int(v) for v in str(spec).split(":"))
    except ValueError:
        raise RndfError(f"eval.trials={spec}: write START:END (e.g. 0:50)") from None
    if not 0 <= start < end <= n_trials:
        raise RndfError(f"eval.trials={spec}: needs 0 <= START < END <= eval.n_trials ({n_trials})")
    return list(range(start, end))


def write_run(out: Path, records: list[TrialRecord], task: str, pose: str, method: str, seed: int, split: str,
              resumed: int, run_prov: dict) -> dict:
    """An evaluation run dir from its records: trials.jsonl, metrics.json (the figures),
    table.md and provenance.json; the metrics with the table."""
    from rndf.evaluation.relational import markdown_table, summarise
    from rndf.io import atomic_path, write_json

    metrics = summarise(records, task, pose, method)
    metrics.update(seed=seed, split=split, resumed_trials=resumed)
    with atomic_path(out / "trials.jsonl") as tmp:
        tmp.write_text("".join(record_line(r) for r in records))
    write_json(out / RUN_PROVENANCE, run_prov)
    write_json(out / "metrics.json", metrics)
    table = markdown_table([metrics])
    with atomic_path(out / "table.md") as tmp:
        tmp.write_text(table + "\n")
    return {**metrics, "table": table}


@contextmanager
def _trial_pool(cfg: DictConfig, workers: int, parents, children):
    """`eval.workers` > 1: a map over trial indices that judges them in that many processes (spawned,
    each with its own PyBullet client, predictor and eval.threads // workers torch threads, on the
    instances this process loaded or imported), yielding the records in index order; None (judge in
    this process) for one worker. A trial's outcome depends only on (seed, task, pose mode, index),
    so the records are those of one process."""
    if workers == 1:
        yield None
        return
    import multiprocessing as mp

    resolved = to_plain(cfg)
    resolved.pop("hydra", None)
    threads = max(1, int(cfg.eval.threads) // workers)
    with mp.get_context("spawn").Pool(workers, _worker_init, (resolved, threads, parents, children)) as pool:
        yield lambda indices: pool.imap(_worker_trial, indices)


_WORKER: dict = {}


def _worker_init(resolved: dict, threads: int, parents, children) -> None:
    import torch

    from rndf.sim import Scene
    from rndf.tasks.spec import TaskSpec

    torch.set_num_threads(threads)
    cfg = OmegaConf.create(resolved)
    task = TaskSpec.from_config(to_plain(cfg.task))
    scene_cfg = to_plain(cfg.scene)
    predict = build_predictor(cfg, task)
    from rndf.evaluation.observation import build_observer
    from rndf.objects.splits import reading_test_split

    with reading_test_split("rndf.evaluation.runner"):
        observer = build_observer(cfg, task)
    from rndf.evaluation.execution import build_execution

    _WORKER.update(cfg=cfg, task=task, parents=parents, children=children, predict=predict, place=placer(cfg),
                   scene=Scene(scene_cfg), observer=observer, execute=build_execution(cfg, task))


def _worker_trial(index: int) -> TrialRecord:
    from rndf.evaluation.relational import run_trial

    w = _WORKER
    return run_trial(w["scene"], w["task"], w["cfg"].eval.pose, w["predict"], w["parents"], w["children"],
                     int(w["cfg"].eval.seed), index, None, w["place"], w["observer"], w["execute"])


# Each judged trial is appended to PARTIAL as it ends, so a killed run resumes; a finished run's
# provenance.json keeps its resume key, so running the same setting again (or a longer run) reuses its trials.
# Settings that do not change any trial's outcome (threads and device: up to float rounding): a run
# differing only in these may resume.
_NOT_IN_RESUME_KEY = ("n_trials", "trials", "threads", "workers", "device", "out_dir", "resume", "record",
                      "record_formats", "record_every", "record_sim_every")
# profile keys that say how the learned inputs are made (the checkpoints and their data are inputs,
# hashed in the key): a longer NDF schedule in the profile leaves a run on the same files its key
_PROFILE_NOT_IN_RESUME_KEY = ("sdf", "ndf_data", "train_ndf", "train_ebm")


def resume_key(cfg: DictConfig, prov: dict) -> str:
    """The config (less n_trials, threads, output and recording settings) and every input file's hash.

    The code is not in the key (a killed run resumes after a fix; a finished run is reused only by the
    same code, its source hash): to judge every trial again, run with eval.resume=false."""
    from rndf.provenance import config_hash

    resolved = to_plain(cfg)
    resolved.pop("hydra", None)
    resolved["eval"] = {k: v for k, v in resolved["eval"].items() if k not in _NOT_IN_RESUME_KEY}
    resolved["profile"] = {k: v for k, v in resolved["profile"].items() if k not in _PROFILE_NOT_IN_RESUME_KEY}
    return config_hash({"config": resolved, "inputs": prov["inputs"]})


def read_partial(path: Path, key: str) -> dict[int, TrialRecord]:
    """Trials of an interrupted run with the same resume key (index -> record); {} otherwise."""
    from rndf.evaluation.trial_log import read_partial_log

    if not path.is_file():
        return {}
    header, records = read_partial_log(path)
    if header.get("resume_key") != key:
        print(f"evaluate: {path} is from another setting (config or inputs differ); starting afresh")
        return {}
    return {rec.trial: rec for rec in records}


def judged_trials(out: Path, key: str, source: str | None) -> dict[int, TrialRecord]:
    """Trials already judged in `out` with the same resume key: a killed run's partial log, else a
    finished run's trials.jsonl if the same code (`source`, the sources' hash; None: never) made it
    (index -> record)."""
    from rndf.evaluation.trial_log import read_records

    done = read_partial(out / PARTIAL, key)
    if done:
        print(f"evaluate: resuming {out / PARTIAL}: {len(done)} trials already judged")
        return done
    metrics, trials = out / "metrics.json", out / "trials.jsonl"
    if source is None or not (metrics.is_file() and trials.is_file()):
        return {}
    try:
        finished = json.loads((out / RUN_PROVENANCE).read_text())
        same = finished["resume_key"] == key and finished["source_sha256"] == source
    except (OSError, json.JSONDecodeError, KeyError, TypeError):
        same = False
    if not same:
        return {}
    done = {rec.trial: rec for rec in read_records(trials)}
    print(f"evaluate: {out} is a finished run of the same setting: {len(done)} trials reused")
    return done


@contextmanager
def open_partial(path: Path, key: str, done: dict[int, TrialRecord]):
    """The partial log, rewritten (atomically) with its header and the resumed trials, then appended to."""
    from rndf.io import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps({"resume_key": key}, sort_keys=True) + "\n"
                       + "".join(record_line(done[i]) for i in sorted(done)))
    with path.open("a") as log:
        yield log
