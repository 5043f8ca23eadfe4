"""A picture of an evaluation trial's outcome: its record's instances at their settled poses."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from rndf.config_store import to_plain
from rndf.errors import RndfError

SCENE_CONFIG = Path(__file__).resolve().parents[2] / "conf" / "scene" / "reference.yaml"


def render_trial(run_dir: str | Path, trial: int, out: str | Path, objects_dir: str | Path | None = None,
                 size: tuple[int, int] = (640, 480), yaw: float = 140.0, pitch: float = -15.0,
                 distance: float = 0.55) -> Path:
    """Render trial `trial` of the evaluation in `run_dir` (the parent at its judged pose, the child
    at its final pose after the physics check, on the table) into the PNG `out`."""
    from omegaconf import OmegaConf
    from PIL import Image

    from rndf.objects.instance import ObjectInstance
    from rndf.provenance import run_provenance
    from rndf.sim import Camera, Scene
    from rndf.tasks import load_task

    run_dir = Path(run_dir)
    metrics_path, trials_path = run_dir / "metrics.json", run_dir / "trials.jsonl"
    if not (metrics_path.is_file() and trials_path.is_file()):
        raise RndfError(f"{run_dir} is not an evaluation run dir (no metrics.json and trials.jsonl)")
    task = load_task(json.loads(metrics_path.read_text())["task"])
    from rndf.evaluation.trial_log import read_records

    records = {r.trial: r for r in read_records(trials_path)}
    record = records.get(trial)
    if record is None or record.judged.final_child_pose is None:
        raise RndfError(f"{run_dir}: trial {trial} has no settled state recorded (trials: 0-{len(records) - 1})")
    objects = Path(objects_dir or run_provenance(run_dir).get("objects_dir") or "data/objects")

    def instance(category: str, name: str) -> ObjectInstance:
        path = objects / category / f"{name}.json"
        if not path.is_file():
            raise RndfError(f"instance {name} is not under {objects / category}; pass --objects-dir")
        return ObjectInstance.load(path)

    parent, child = instance(task.parent, record.parent), instance(task.child, record.child)
    parent_pose = np.asarray(record.parent_judged_pose, float)
    scene_cfg = to_plain(OmegaConf.load(SCENE_CONFIG))
    with Scene(scene_cfg) as scene:
        scene.add_object(parent, parent_pose, fixed=True, rgba=(0.55, 0.6, 0.7, 1))
        scene.add_object(child, np.asarray(record.judged.final_child_pose, float), fixed=True, rgba=(0.85, 0.35, 0.25, 1))
        focus = parent_pose[:3, 3] + np.array([0.0, 0.0, 0.5 * float(parent.meta["bounds"][1][2])])
        camera = Camera.look_at(focus, distance, yaw, pitch, width=size[0], height=size[1], fov_deg=45.0)
        image = scene.render_rgb(camera)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(out)
    return out
