"""The stage entry points as users run them: layout, errors, sweeps, DVC reproduction."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from rndf.io import sha256_tree

REPO = Path(__file__).resolve().parents[2]


def run(args: list[str], cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    proc = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"{args} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def stage(name: str, *overrides: str, cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    return run([sys.executable, "-m", f"pipelines.{name}", *overrides,
                f"hydra.run.dir={cwd}/hydra", f"hydra.sweep.dir={cwd}/hydra_multi"], cwd, check)


def test_make_objects_writes_exactly_the_documented_layout(tmp_path):
    stage("make_objects", "category=mug", f"out_dir={tmp_path}/objs", "n=5", "seed=3", cwd=tmp_path)
    files = sorted(p.name for p in (tmp_path / "objs" / "mug").iterdir())
    expected = sorted([f"mug_{i:04d}{s}" for i in range(5) for s in (".obj", "_collision.obj", ".json")]
                      + ["manifest.json"])
    assert files == expected
    assert [p.name for p in (tmp_path / "objs").iterdir()] == ["mug"]


def test_same_seed_same_bytes_different_seed_different_instances(tmp_path):
    for out, seed in (("a", 1), ("b", 1), ("c", 2)):
        stage("make_objects", "category=bottle", f"out_dir={tmp_path}/{out}", "n=3", f"seed={seed}",
              cwd=tmp_path)
        stage("make_sdf", "category=bottle", "profile=quick", f"objects_dir={tmp_path}/{out}",
              f"out_dir={tmp_path}/{out}_sdf", f"seed={seed}", cwd=tmp_path)
    h = {k: sha256_tree(tmp_path / k / "bottle") for k in "abc"}
    assert h["a"] == h["b"] and h["a"] != h["c"]
    assert sha256_tree(tmp_path / "a_sdf") == sha256_tree(tmp_path / "b_sdf")
    a, c = ((tmp_path / k / "bottle" / "bottle_0000.obj").read_bytes() for k in "ac")
    assert a != c


@pytest.mark.parametrize("overrides, message", [
    (["category=teapot"], "unknown category 'teapot'; choose one of"),
    (["profile=huge"], "unknown profile 'huge'"),
])
def test_unknown_choices_are_one_line_errors(tmp_path, overrides, message):
    proc = stage("make_objects", *overrides, f"out_dir={tmp_path}/o", cwd=tmp_path, check=False)
    assert proc.returncode == 2
    assert message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_output_directory_that_is_a_file_is_a_one_line_error(tmp_path):
    (tmp_path / "taken").write_text("a file")
    proc = stage("make_objects", "category=bowl", f"out_dir={tmp_path}/taken", "n=2", cwd=tmp_path,
                 check=False)
    assert proc.returncode == 2 and "is a file" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert (tmp_path / "taken").read_text() == "a file"


def test_multirun_sweeps_over_categories(tmp_path):
    stage("make_objects", "--multirun", "category=mug,rack", f"out_dir={tmp_path}/objs", "n=2",
          cwd=tmp_path)
    assert sorted(p.name for p in (tmp_path / "objs").iterdir()) == ["mug", "rack"]


def test_params_yaml_matches_conf():
    from pipelines.export_params import composed_params

    committed = yaml.safe_load((REPO / "params.yaml").read_text())
    assert committed == yaml.safe_load(composed_params()), \
        "params.yaml drifted from conf/: run `python -m pipelines.export_params`"


def _project_copy(tmp_path: Path) -> Path:
    """The code, configs and dvc.yaml of this project in a fresh directory (no data, no git)."""
    work = tmp_path / "proj"
    work.mkdir()
    for name in ("conf", "pipelines", "rndf"):
        shutil.copytree(REPO / name, work / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("dvc.yaml", ".dvcignore"):
        shutil.copy(REPO / name, work / name)
    return work


def test_dvc_repro_offline_is_reproducible(tmp_path):
    work = _project_copy(tmp_path)
    dvc = str(Path(sys.executable).parent / "dvc")
    run([dvc, "init", "--no-scm", "-q"], work)
    run([sys.executable, "-m", "pipelines.export_params", "profile=quick", "categories=[mug,container]"],
        work)
    run([dvc, "repro", "-q", "ndf_data"], work)   # the data stages; training is tested on its own
    lock = yaml.safe_load((work / "dvc.lock").read_text())
    assert set(lock["stages"]) == {f"{s}@{c}" for s in ("objects", "sdf", "ndf_data")
                                   for c in ("mug", "container")}
    first = {k: [o["md5"] for o in v["outs"]] for k, v in lock["stages"].items()}
    run([dvc, "repro", "-f", "-q", "ndf_data@mug", "sdf@container"], work)
    lock = yaml.safe_load((work / "dvc.lock").read_text())
    assert {k: [o["md5"] for o in v["outs"]] for k, v in lock["stages"].items()} == first
    assert "up to date" in run([dvc, "status", "ndf_data"], work).stdout


@pytest.mark.slow   # tens of minutes on 2 cores: every stage of the graph at the quick profile
def test_a_fresh_copy_runs_the_whole_graph_at_the_quick_profile_and_then_nothing(tmp_path):
    """`python -m pipelines.export_params profile=quick && dvc repro` in a fresh copy runs every
    stage (training, energies, the evaluation matrix and the report included); then `dvc status`
    is clean and a second `dvc repro` runs nothing."""
    work = _project_copy(tmp_path)
    shutil.copytree(REPO / "metrics" / "speed", work / "metrics" / "speed")   # a committed input of the report
    (work / ".gitignore").write_text("outputs/\n__pycache__/\n")
    dvc = str(Path(sys.executable).parent / "dvc")
    run(["git", "init", "-q"], work)
    run([dvc, "init", "-q"], work)
    run([sys.executable, "-m", "pipelines.export_params", "profile=quick"], work)
    out = subprocess.run([dvc, "repro", "-q"], cwd=work, capture_output=True, text=True, timeout=3600,
                         env={**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"})
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    lock = yaml.safe_load((work / "dvc.lock").read_text())
    stages = {k.split("@")[0] for k in lock["stages"]}
    assert stages == set(yaml.safe_load((work / "dvc.yaml").read_text())["stages"]), stages
    assert "Data and pipelines are up to date" in run([dvc, "status"], work).stdout
    again = run([dvc, "repro"], work).stdout
    assert "Running stage" not in again, again[-2000:]


def test_the_dvc_task_list_is_the_task_configs_with_their_categories():
    import yaml

    from rndf.tasks import load_task

    params = yaml.safe_load((REPO / "params.yaml").read_text())
    assert set(params["object_sets"]) == {p.stem for p in (REPO / "conf" / "category").glob("*.yaml")}
    assert set(params["categories"]) <= set(params["object_sets"])
    tasks = params["tasks"]
    assert set(tasks) == {p.stem for p in (REPO / "conf" / "task").glob("*.yaml")}
    for name, cats in tasks.items():
        spec = load_task(name)
        assert (cats["parent"], cats["child"]) == (spec.parent, spec.child)
        assert (cats["parent_ndf"], cats["child_ndf"]) == (spec.parent_ndf, spec.child_ndf)
    methods = yaml.safe_load((REPO / "params.yaml").read_text())["evaluation"]
    assert set(methods["methods"]) | set(methods["reference_methods"]) | set(methods["trained_baselines"]) == \
        {p.stem for p in (REPO / "conf" / "method").glob("*.yaml")}
    stages = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
    assert all(f"train_{m}" in stages and f"evaluate_{m}" in stages for m in methods["trained_baselines"])


def test_the_dvc_graph_is_one_definition_per_stage_and_the_matrix_reads_params():
    import yaml

    stages = yaml.safe_load((REPO / "dvc.yaml").read_text())["stages"]
    assert len(stages) <= 15, sorted(stages)
    for name in ("demos", "build_targets", "build_patches", "train_ebm", "ablation"):
        assert stages[name]["foreach"] == "${tasks}", name
    for name in ("evaluate", "evaluate_reference"):
        assert stages[name]["matrix"]["task"] == "${tasks}"
        assert "models" not in stages[name]["deps"], f"{name} depends on the whole models/ directory"


def test_dvc_exp_run_set_changes_what_runs_and_exp_show_lists_the_metrics(tmp_path):
    """`dvc exp run -S key=value` recomposes params.yaml from conf/ (DVC's Hydra integration) and
    reruns what the change touches; `dvc exp show` puts the experiments' metrics side by side."""
    import json

    work = _project_copy(tmp_path)
    (work / ".gitignore").write_text("outputs/\n__pycache__/\n")
    dvc = str(Path(sys.executable).parent / "dvc")
    run(["git", "init", "-q"], work)
    run(["git", "config", "user.email", "test@rndf"], work)
    run(["git", "config", "user.name", "rndf test"], work)
    run([dvc, "init", "-q"], work)
    run([dvc, "config", "hydra.enabled", "true"], work)
    run([sys.executable, "-m", "pipelines.export_params", "profile=quick", "categories=[mug]"], work)
    run(["git", "add", "-A"], work)
    run(["git", "commit", "-qm", "init"], work)
    base = ["-S", "profile=quick", "-S", "categories=[mug]"]
    for steps in (2, 3):
        run([dvc, "exp", "run", "-q", "train_ndf@mug", *base, "-S", f"profile.train_ndf.max_steps={steps}",
             "-n", f"steps{steps}"], work)
        params = yaml.safe_load((work / "params.yaml").read_text())
        assert params["profile"]["name"] == "quick" and params["profile"]["train_ndf"]["max_steps"] == steps
        metrics = json.loads((work / "models" / "ndf_mug.metrics.json").read_text())
        assert metrics["steps"] == steps
    shown = json.loads(run([dvc, "exp", "show", "--json"], work).stdout)
    steps_by_name = {}
    for commit in shown:
        for exp in commit.get("experiments") or []:
            for rev in exp.get("revs", []):
                data = rev.get("data") or {}
                m = (data.get("metrics") or {}).get("models/ndf_mug.metrics.json", {}).get("data", {})
                if rev.get("name"):
                    steps_by_name[rev["name"]] = m.get("steps")
    assert steps_by_name == {"steps2": 2, "steps3": 3}, steps_by_name
    table = run([dvc, "exp", "show", "--no-pager", "--md", "--only-changed"], work).stdout
    assert "steps2" in table and "steps3" in table


def test_multirun_sweeps_an_evaluation_over_tasks(tmp_path, objects_dir):
    stage("evaluate", "--multirun", "task=bowl_on_mug,bottle_in_container", "eval.method=oracle",
          "eval.n_trials=1", f"objects_dir={objects_dir}", f"eval.out_dir={tmp_path}/sweep/${{task.name}}",
          cwd=tmp_path)
    import json

    for task in ("bowl_on_mug", "bottle_in_container"):
        m = json.loads((tmp_path / "sweep" / task / "metrics.json").read_text())
        assert m["task"] == task and m["n_trials"] == 1 and m["success_rate"] == 1.0


def test_eval_ndf_records_the_gate_it_ran_as_values(tmp_path, ranges):
    """The eval file says which protocol produced its figures: the numbers, not `${profile...}`."""
    import json

    import torch

    from rndf.models import NDF, NDFConfig, save_ndf
    from rndf.objects.dataset import make_procedural

    make_procedural("mug", ranges["mug"], tmp_path / "objects", {"val": 2}, seed=0)
    torch.manual_seed(0)
    cfg = NDFConfig(encoder_width=16, latent_dim=32, decoder_width=32, n_blocks=2, knn=8)
    save_ndf(tmp_path / "ndf_mug.ckpt", NDF(cfg, "mug"), {"model": cfg.to_dict()}, "abc", {"git_rev": "x"})
    stage("eval_ndf", "category=mug", "profile=quick", "threads=1", f"objects_dir={tmp_path / 'objects'}",
          f"checkpoint={tmp_path / 'ndf_mug.ckpt'}", f"out_path={tmp_path / 'eval.json'}",
          "profile.keypoints.n_pairs=2", "profile.keypoints.n_iters=3", "gate.n_inits=2", "gate.n_query=50",
          "gate.n_points=200", "reconstruction_points=2000", cwd=tmp_path)
    out = json.loads((tmp_path / "eval.json").read_text())
    assert out["gate"]["n_pairs"] == 2 and out["gate"]["n_iters"] == 3 and out["gate"]["n_inits"] == 2
    assert [len(f["errors_m"]) for f in out["frames"]] == [2, 2]


def test_the_dvc_remote_moves_a_stage_output_between_two_clones(tmp_path):
    """The committed .dvc/config names a default store; setup points a checkout elsewhere through
    .dvc/config.local, and `dvc push` in one clone then `dvc pull` in another gives the same bytes."""
    origin = _project_copy(tmp_path)
    shutil.copytree(REPO / ".dvc", origin / ".dvc", ignore=shutil.ignore_patterns("cache", "tmp", "config.local"))
    (origin / ".gitignore").write_text("outputs/\n__pycache__/\n")
    dvc = str(Path(sys.executable).parent / "dvc")
    store = tmp_path / "store"
    run(["git", "init", "-q"], origin)
    run(["git", "config", "user.email", "test@rndf"], origin)
    run(["git", "config", "user.name", "rndf test"], origin)
    assert run([dvc, "config", "remote.storage.url"], origin).stdout.strip() == str(tmp_path / "rndf-dvc-storage")
    run([sys.executable, "-m", "pipelines.export_params", "profile=quick", "categories=[mug]"], origin)
    run([dvc, "repro", "-q", "objects@mug"], origin)
    run(["git", "add", "-A"], origin)
    run(["git", "commit", "-qm", "objects"], origin)
    run([dvc, "remote", "modify", "--local", "storage", "url", str(store)], origin)
    run([dvc, "push", "-q"], origin)
    clone = tmp_path / "clone"
    run(["git", "clone", "-q", str(origin), str(clone)], tmp_path)
    run([dvc, "remote", "modify", "--local", "storage", "url", str(store)], clone)
    assert not (clone / "data" / "objects" / "mug").exists()
    run([dvc, "pull", "-q", "objects@mug"], clone)
    assert sha256_tree(clone / "data" / "objects" / "mug") == sha256_tree(origin / "data" / "objects" / "mug")
    assert "up to date" in run([dvc, "status", "objects@mug"], clone).stdout


def test_each_multirun_job_writes_its_own_outputs_under_the_stages_name(tmp_path, objects_dir):
    """A sweep over a key the default output paths do not name (here the seed) must not resume or
    overwrite one job's results with another's: `${per_job:...}` puts them in each job's dir."""
    import json

    stage("evaluate", "--multirun", "eval.seed=1,2", "method=oracle", "task=bowl_on_mug", "eval.n_trials=1",
          f"objects_dir={objects_dir}", cwd=tmp_path)     # the sweep dir: tmp_path/hydra_multi
    sweep = tmp_path / "hydra_multi"
    seeds = [json.loads((sweep / str(j) / "oracle_upright" / "metrics.json").read_text())["seed"] for j in (0, 1)]
    assert seeds == [1, 2] and not (tmp_path / "outputs" / "evaluate").exists()
    hydra_cfg = yaml.safe_load((sweep / "0" / ".hydra" / "hydra.yaml").read_text())
    assert hydra_cfg["hydra"]["job"]["name"] == "evaluate"


@pytest.mark.parametrize("launcher", ["joblib", "submitit_local"])
def test_a_sweep_runs_its_jobs_through_a_hydra_launcher(tmp_path, objects_dir, launcher):
    """Parallel local sweeps (hydra-joblib-launcher) and the cluster path (hydra-submitit-launcher,
    the `cluster` extra; its local executor runs the jobs as a Slurm executor would)."""
    import json

    if launcher.startswith("submitit"):
        pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    extra = ["hydra.launcher.n_jobs=2"] if launcher == "joblib" else ["hydra.launcher.timeout_min=5"]
    stage("evaluate", "--multirun", f"hydra/launcher={launcher}", *extra, "eval.seed=1,2", "method=oracle",
          "task=bowl_on_mug", "eval.n_trials=1", f"objects_dir={objects_dir}", cwd=tmp_path)
    sweep = tmp_path / "hydra_multi"
    assert [json.loads((sweep / str(j) / "oracle_upright" / "metrics.json").read_text())["seed"]
            for j in (0, 1)] == [1, 2]
