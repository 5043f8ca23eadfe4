"""Stage: evaluate a method on a relational task over trials in PyBullet; metrics and records."""

from __future__ import annotations

import json
import time
from contextlib import contextmanager
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from pipelines._run import stage_main

METHODS = ("rndf", "rndf_ebm", "patch_match", "oracle")


def _instances(cfg: DictConfig, role: str):
    """Procedural instances of the split, or a user mesh directory imported with the same loader."""
    from rndf.errors import RndfError
    from rndf.objects.importer import import_directory
    from rndf.objects.instance import list_instances

    side = cfg.task[role]
    category = side.category
    if side.get("mesh_dir"):
        cat_cfg = OmegaConf.load(Path(__file__).resolve().parents[1] / "conf" / "category" / f"{category}.yaml")
        out = Path(cfg.eval.out_dir) / "imported"
        import_directory(category, side.mesh_dir, out, height_range=cat_cfg.import_height, val_fraction=0.0, test_fraction=1.0,
                         coacd_cfg=OmegaConf.to_container(cfg.objects["import"].coacd),
                         shell=cfg.objects["import"].shell)
        found = list_instances(out / category)
    else:
        found = list_instances(Path(cfg.objects_dir) / category, cfg.eval.split)
    if not found:
        raise RndfError(f"no {category} instances to evaluate on")
    return found


def recorded_localisations(cfg: DictConfig, task):
    """`eval.predictions_from`: each trial's R-NDF relative pose (and localisation info) from an
    earlier run of rndf or rndf_ebm on the same setting, index -> (T_B, info, record). The run's
    task, pose mode, seed and split must be this one's; each record's pair and poses are checked
    against the trial when it is used."""
    from rndf.errors import RndfError
    from rndf.evaluation.trial_log import parse_records

    run = Path(cfg.eval.predictions_from)
    metrics_path, trials_path = run / "metrics.json", run / "trials.jsonl"
    if not metrics_path.is_file() or not trials_path.is_file():
        raise RndfError(f"eval.predictions_from={run}: no metrics.json and trials.jsonl there (a finished "
                        "evaluation run's directory)")
    m = json.loads(metrics_path.read_text())
    want = {"task": task.name, "pose": cfg.eval.pose}
    got = {"task": m.get("task"), "pose": m.get("pose")}
    if got != want or m.get("method") not in ("rndf", "rndf_ebm"):
        raise RndfError(f"eval.predictions_from={run}: a {m.get('method')} run of {got['task']} / {got['pose']}; "
                        f"reusing localisations needs an rndf or rndf_ebm run of {want['task']} / {want['pose']}")
    if "seed" in m and (m["seed"], m.get("split")) != (cfg.eval.seed, cfg.eval.split):
        raise RndfError(f"eval.predictions_from={run}: run with seed {m['seed']} on the {m.get('split')} split, "
                        f"this evaluation has seed {cfg.eval.seed} on {cfg.eval.split}")
    out = {}
    for r in parse_records(trials_path.read_text().splitlines()):
        if "T_B" not in r:
            continue
        i = r.get("info", {})
        info = {k: i[k] for k in ("parent_loss", "child_loss", *QUERY_KEYS) if k in i}
        # a registered run keeps the localised frames as they were found
        info.update({k: i[f"{k}_before_registration"] for k in QUERY_KEYS if f"{k}_before_registration" in i})
        # a placed run keeps the unplaced poses; an rndf_ebm run's R-NDF pose is its unrefined one
        T_B = i.get("T_B_before_registration", i.get("T_B_before_refinement_before_placement", i.get(
            "T_B_before_refinement", i.get("T_B_before_placement", r["T_B"]))))
        out[int(r["trial"])] = (T_B, info, r)
    return out


QUERY_KEYS = ("parent_query_origin", "child_query_origin", "parent_query_pose", "child_query_pose")


def registration(cfg: DictConfig, task):
    """`eval.local_registration`: refine(T_B, info, parent_points, child_points) -> (T_B, info), the
    localised query frames registered onto the clouds by the demos' patches; None when off."""
    import numpy as np

    from rndf.errors import RndfError
    from rndf.inference.local_registration import DemoPatches, LocalRegistrationSettings, refine_relation

    c = OmegaConf.to_container(cfg.eval.local_registration, resolve=True)
    if not c.pop("enabled"):
        return None
    patches = DemoPatches.load(c.pop("patches"), task=task.name)
    settings = LocalRegistrationSettings(**c)

    def refine(T_B, info, parent_points, child_points):
        if "parent_query_pose" not in info or "child_query_pose" not in info:
            raise RndfError("eval.local_registration needs the localised query poses; the run in "
                            "eval.predictions_from predates them: evaluate without predictions_from")
        t0 = time.perf_counter()
        T_reg, poses, reg = refine_relation(info["parent_query_pose"], info["child_query_pose"], parent_points,
                                            child_points, patches, settings)
        out = dict(info, T_B_before_registration=np.asarray(T_B).tolist(),
                   registration={**reg, "seconds": time.perf_counter() - t0})
        for role in settings.roles:
            for k in (f"{role}_query_pose", f"{role}_query_origin"):
                out[f"{k}_before_registration"] = info[k]
            out[f"{role}_query_pose"] = poses[role].tolist()
            out[f"{role}_query_origin"] = poses[role][:3, 3].tolist()
        return T_reg, out
    return refine


def predictor(cfg: DictConfig, task):
    from rndf.errors import RndfError

    method = cfg.eval.method
    if method not in METHODS:
        raise RndfError(f"eval.method must be one of {', '.join(METHODS)}, not '{method}'")
    if cfg.eval.get("predictions_from") and method not in ("rndf", "rndf_ebm"):
        raise RndfError(f"eval.predictions_from reuses R-NDF localisations: it needs eval.method rndf or "
                        f"rndf_ebm, not {method}")
    if method in ("rndf", "rndf_ebm"):
        import numpy as np

        from rndf.evaluation.relational import setup_matches
        from rndf.inference.relation import LocalizeSettings, RelationTargets, infer_relation
        from rndf.models import load_ndf

        from rndf.devices import resolve_device

        device = resolve_device(cfg.eval.get("device", "cpu"), "eval.device")     # where the localisation runs
        parent_ndf = load_ndf(cfg.eval.parent_checkpoint, category=task.parent, device=device)
        child_ndf = load_ndf(cfg.eval.child_checkpoint, category=task.child, device=device)
        targets = RelationTargets.load(cfg.eval.targets, task=task.name)
        targets.check_models(parent_ndf, child_ndf)
        settings = LocalizeSettings(**OmegaConf.to_container(cfg.eval.localize))
        recorded = recorded_localisations(cfg, task) if cfg.eval.get("predictions_from") else None
        refiner = None
        if method == "rndf_ebm":
            from rndf.inference.refine import EnergyRefiner, RefineSettings

            # the energy descent runs on the CPU, with its own copies of the NDFs
            on_cpu = ((parent_ndf, child_ndf) if device.type == "cpu" else
                      (load_ndf(cfg.eval.parent_checkpoint, category=task.parent),
                       load_ndf(cfg.eval.child_checkpoint, category=task.child)))
            refiner = EnergyRefiner(cfg.eval.ebm, task.name, *on_cpu,
                                    RefineSettings(**OmegaConf.to_container(cfg.eval.refine, resolve=True)))

        def localise(parent_points, child_points, seed, recorder, index, setup):
            if recorded is None:
                res = infer_relation(parent_ndf, child_ndf, targets, parent_points, child_points, settings, seed,
                                     recorder)
                return res.T_B, {"parent_loss": res.parent_frame.loss, "child_loss": res.child_frame.loss,
                                 "parent_localise_seconds": res.parent_frame.seconds,
                                 "child_localise_seconds": res.child_frame.seconds,
                                 "parent_query_origin": res.parent_frame.pose[:3, 3].tolist(),
                                 "child_query_origin": res.child_frame.pose[:3, 3].tolist(),
                                 "parent_query_pose": res.parent_frame.pose.tolist(),
                                 "child_query_pose": res.child_frame.pose.tolist()}
            if index not in recorded:
                raise RndfError(f"eval.predictions_from={cfg.eval.predictions_from} has no prediction for trial {index}")
            T_B, info, r = recorded[index]
            if not setup_matches(setup, r):
                raise RndfError(f"eval.predictions_from={cfg.eval.predictions_from}: trial {index} was another pair or "
                                "pose (a run of another seed, split or object set)")
            return np.asarray(T_B, float), {**info, "localisations_from": str(cfg.eval.predictions_from)}

        register = registration(cfg, task)

        def predict(parent_points, child_points, seed, recorder=None, index=None, setup=None):
            T_B, info = localise(parent_points, child_points, seed, recorder, index, setup)
            if register is not None:
                T_B, info = register(T_B, info, parent_points, child_points)
            if refiner is None:
                return T_B, info
            t0 = time.perf_counter()
            ref = refiner(parent_points, child_points, T_B, seed)
            info.update(T_B_before_refinement=T_B.tolist(), energies=ref.energies,
                        refine_shift_m=ref.shift_m, refine_rotation_deg=ref.rotation_deg,
                        refine_seconds=time.perf_counter() - t0)
            return ref.T_B, info
        predict.accepts_recorder = recorded is None
        predict.needs_index = recorded is not None
        return predict
    if method == "patch_match":
        from rndf.baselines.patch_match import patch_match_relation
        from rndf.demos import read_demos

        demos = read_demos(cfg.eval.demos_dir, task=task.name)

        def predict(parent_points, child_points, seed):
            pm = cfg.eval.patch_match
            return patch_match_relation(demos, parent_points, child_points, pm.voxel, seed, pm.ransac_iters,
                                        pm.get("ransac", "open3d"))
        return predict
    return None   # oracle: handled with the true poses in evaluate()


def placer(cfg: DictConfig):
    """The final clearance step (`eval.clearance`), for every method but the oracle; None when off."""
    from rndf.evaluation.relational import clearance_placer
    from rndf.inference.clearance import ClearanceSettings

    c = OmegaConf.to_container(cfg.eval.clearance)
    if not c.pop("enabled") or cfg.eval.method == "oracle":
        return None
    return clearance_placer(ClearanceSettings(**c))


def provenance(cfg: DictConfig, task) -> dict:
    """Git revision, config hash and the sha256 of every file the method reads (lineage walks these)."""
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
    if cfg.eval.get("predictions_from"):
        inputs.append(str(Path(cfg.eval.predictions_from) / "trials.jsonl"))
    for role in ("parent", "child"):
        side = cfg.task[role]
        if not side.get("mesh_dir"):
            inputs.append(str(Path(cfg.objects_dir) / side.category / "manifest.json"))
    resolved = OmegaConf.to_container(cfg, resolve=True)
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
    import numpy as np
    import torch

    from rndf.evaluation.relational import markdown_table, run_trials, summarise
    from rndf.tasks.success import CRITERIA
    from rndf.errors import RndfError
    from rndf.io import atomic_path, ensure_dir, write_json
    from rndf.objects.splits import reading_test_split
    from rndf.tasks.spec import TaskSpec

    workers = int(cfg.eval.workers)
    if workers < 1:
        raise RndfError(f"eval.workers={workers}: at least 1 process")
    if workers > 1 and cfg.eval.record:
        raise RndfError("eval.workers > 1 does not record trials (eval.record=true): record with eval.workers=1")
    torch.set_num_threads(int(cfg.eval.threads))
    task = TaskSpec.from_config(OmegaConf.to_container(cfg.task, resolve=True))
    with reading_test_split("pipelines.evaluate"):   # the evaluation is the test split's one reader
        parents, children = _instances(cfg, "parent"), _instances(cfg, "child")
    predict = predictor(cfg, task)
    scene_cfg = OmegaConf.to_container(cfg.scene, resolve=True)
    if predict is None:
        predict = _oracle_predictor(task, scene_cfg)
    out = ensure_dir(cfg.eval.out_dir)
    prov = provenance(cfg, task)
    recorder_for = _recording_for(cfg, task, out, prov) if cfg.eval.record else None
    partial = out / PARTIAL
    key = resume_key(cfg, prov)
    # a recording run judges its trials again (a finished run's trials have no recordings to reuse)
    source = None if cfg.eval.record else prov["source_sha256"]
    done = judged_trials(out, key, source) if cfg.eval.get("resume", True) else {}
    n_trials = int(cfg.eval.n_trials)
    with open_partial(partial, key, done) as log, _trial_pool(cfg, workers, parents, children) as map_trials:
        def on_trial(rec: dict) -> None:
            log.write(json.dumps(rec, sort_keys=True) + "\n")
            log.flush()
            missed = [c for c in CRITERIA if not rec.get(c)]
            print(f"trial {rec['trial'] + 1}/{n_trials}: " + ("success" if rec["success"] else
                  f"failed ({rec.get('error') or ', '.join(missed)})") + f", {rec['seconds']:.1f} s", flush=True)

        records = run_trials(task, cfg.eval.pose, predict, parents, children, scene_cfg, n_trials,
                             int(cfg.eval.seed), on_trial=on_trial, recorder_for=recorder_for, done=done,
                             place=placer(cfg), map_trials=map_trials)
    metrics = summarise(records, task.name, cfg.eval.pose, cfg.eval.method)
    metrics.update(seed=int(cfg.eval.seed), split=str(cfg.eval.split),
                   resumed_trials=sum(r["trial"] in done for r in records))
    # what made the figures, beside them (so that `dvc metrics show` tables only figures)
    run_prov = {**prov, "resume_key": key, "objects_dir": str(cfg.objects_dir)}
    if cfg.eval.get("predictions_from"):
        run_prov["localisations_from"] = str(cfg.eval.predictions_from)
    with atomic_path(out / "trials.jsonl") as tmp:
        tmp.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in records))
    write_json(out / RUN_PROVENANCE, run_prov)
    write_json(out / "metrics.json", metrics)
    table = markdown_table([metrics])
    with atomic_path(out / "table.md") as tmp:
        tmp.write_text(table + "\n")
    partial.unlink(missing_ok=True)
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

    resolved = OmegaConf.to_container(cfg, resolve=True)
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
    task = TaskSpec.from_config(OmegaConf.to_container(cfg.task, resolve=True))
    scene_cfg = OmegaConf.to_container(cfg.scene, resolve=True)
    predict = predictor(cfg, task) or _oracle_predictor(task, scene_cfg)
    _WORKER.update(cfg=cfg, task=task, parents=parents, children=children, predict=predict, place=placer(cfg),
                   scene=Scene(scene_cfg))


def _worker_trial(index: int) -> dict:
    from rndf.evaluation.relational import run_trial

    w = _WORKER
    return run_trial(w["scene"], w["task"], w["cfg"].eval.pose, w["predict"], w["parents"], w["children"],
                     int(w["cfg"].eval.seed), index, None, w["place"])


# Each judged trial is appended to PARTIAL as it ends, so a killed run resumes; a finished run's
# provenance.json keeps its resume key, so running the same setting again (or a longer run) reuses its trials.
from rndf.evaluation.trial_log import PARTIAL  # noqa: E402
from rndf.provenance import RUN_PROVENANCE  # noqa: E402
# Settings that do not change any trial's outcome (threads and device: up to float rounding): a run
# differing only in these may resume.
_NOT_IN_RESUME_KEY = ("n_trials", "threads", "workers", "device", "out_dir", "resume", "record", "record_formats", "record_every",
                      "record_sim_every")
# profile keys that only say how DVC trains the NDFs (the checkpoints are inputs, hashed in the key);
# dropped rather than kept so that the keys of runs from before they existed stay the same
_PROFILE_NOT_IN_RESUME_KEY = ("ndf_recipe",)


def resume_key(cfg: DictConfig, prov: dict) -> str:
    """The config (less n_trials, threads, output and recording settings) and every input file's hash.

    The code is not in the key (a killed run resumes after a fix; a finished run is reused only by the
    same code, its source hash): to judge every trial again, run with eval.resume=false."""
    from rndf.provenance import config_hash

    resolved = OmegaConf.to_container(cfg, resolve=True)
    resolved.pop("hydra", None)
    resolved["eval"] = {k: v for k, v in resolved["eval"].items() if k not in _NOT_IN_RESUME_KEY}
    resolved["profile"] = {k: v for k, v in resolved["profile"].items() if k not in _PROFILE_NOT_IN_RESUME_KEY}
    return config_hash({"config": resolved, "inputs": prov["inputs"]})


def read_partial(path: Path, key: str) -> dict[int, dict]:
    """Trials of an interrupted run with the same resume key (index -> record); {} otherwise."""
    from rndf.evaluation.trial_log import read_partial_log

    if not path.is_file():
        return {}
    header, records = read_partial_log(path)
    if header.get("resume_key") != key:
        print(f"evaluate: {path} is from another setting (config or inputs differ); starting afresh")
        return {}
    return {int(rec["trial"]): rec for rec in records}


def judged_trials(out: Path, key: str, source: str | None) -> dict[int, dict]:
    """Trials already judged in `out` with the same resume key: a killed run's partial log, else a
    finished run's trials.jsonl if the same code (`source`, the sources' hash; None: never) made it
    (index -> record)."""
    from rndf.evaluation.trial_log import parse_records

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
    done = {int(rec["trial"]): rec for rec in parse_records(trials.read_text().splitlines())}
    print(f"evaluate: {out} is a finished run of the same setting: {len(done)} trials reused")
    return done


@contextmanager
def open_partial(path: Path, key: str, done: dict[int, dict]):
    """The partial log, rewritten (atomically) with its header and the resumed trials, then appended to."""
    from rndf.io import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text("".join(json.dumps(r, sort_keys=True) + "\n"
                               for r in [{"resume_key": key}, *(done[i] for i in sorted(done))]))
    with path.open("a") as log:
        yield log


def _oracle_predictor(task, scene_cfg):
    """T_B from the true poses and semantic frames: an upper bound that checks the harness."""
    import numpy as np

    from rndf.sim import Scene
    from rndf.tasks.oracle import oracle_relation

    scene = Scene(scene_cfg, table=False)

    def predict(parent_points, child_points, seed, setup):
        rel = oracle_relation(scene, setup.parent, setup.child, task.relation, np.random.default_rng(seed))
        return setup.parent_pose @ rel @ np.linalg.inv(setup.child_pose), {}
    predict.needs_truth = True
    return predict


@stage_main("evaluate")
def main(cfg: DictConfig) -> None:
    t0 = time.perf_counter()
    metrics = evaluate(cfg)
    print(metrics.pop("table"))
    print(f"evaluate: {metrics['n_trials']} trials in {time.perf_counter() - t0:.1f} s -> "
          f"{cfg.eval.out_dir}/metrics.json")


if __name__ == "__main__":
    main()
