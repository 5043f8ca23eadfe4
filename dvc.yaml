# Data stages per category. Commands run with the project's virtual environment active
# (`source .venv/bin/activate`). params.yaml is generated from conf/ (pipelines.export_params);
# `dvc exp run -S profile=quick` recomposes it through DVC's Hydra integration.
stages:
  objects:
    foreach: ${categories}
    do:
      cmd: >-
        python -m pipelines.make_objects params_file=params.yaml category=${item} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/objects/${item}
      deps:
        - rndf/objects
        - rndf/io.py
        - rndf/geometry.py
        - rndf/sdf.py
        - pipelines/make_objects.py
        - conf/category/${item}.yaml
      params:
        - seed
        - profile.objects
        - objects
      outs:
        - ${data_root}/objects/${item}
  sdf:
    foreach: ${categories}
    do:
      cmd: >-
        python -m pipelines.make_sdf params_file=params.yaml category=${item} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/sdf/${item}
      deps:
        - rndf/sdf.py
        - rndf/io.py
        - rndf/objects/instance.py
        - rndf/objects/meshio.py
        - rndf/data/sdf_samples.py
        - pipelines/make_sdf.py
        - ${data_root}/objects/${item}
      params:
        - seed
        - profile.sdf
        - sdf
      outs:
        - ${data_root}/sdf/${item}
  ndf_data:
    foreach: ${categories}
    do:
      cmd: >-
        python -m pipelines.make_ndf_data params_file=params.yaml category=${item} profile=${profile.name} seed=${seed}
        data_root=${data_root} n_workers=2 hydra.run.dir=outputs/hydra/dvc/ndf_data/${item}
      deps:
        - rndf/data/ndf_samples.py
        - rndf/sim
        - rndf/io.py
        - rndf/geometry.py
        - rndf/sdf.py
        - rndf/objects/instance.py
        - rndf/objects/meshio.py
        - pipelines/make_ndf_data.py
        - ${data_root}/objects/${item}
        - ${data_root}/sdf/${item}
      params:
        - seed
        - profile.ndf_data
        - ndf_data
        - scene
      outs:
        - ${data_root}/ndf_data/${item}
  train_ndf:
    foreach: ${categories}
    do:
      cmd: >-
        python -m pipelines.train_ndf params_file=params.yaml category=${item} profile=${profile.name} seed=${seed}
        data_root=${data_root} recipe=${profile.ndf_recipe} hydra.run.dir=outputs/hydra/dvc/train_ndf/${item}
      deps:
        - rndf/models/ndf.py
        - rndf/models/vn.py
        - rndf/models/lit.py
        - rndf/models/train.py
        - rndf/models/checkpoint.py
        - rndf/models/phases.py
        - rndf/data/ndf_dataset.py
        - pipelines/train_ndf.py
        - conf/train_ndf.yaml
        - conf/release_phases.yaml
        - ${data_root}/ndf_data/${item}
      params:
        - seed
        - model
        - profile.train_ndf
        - profile.ndf_recipe
        - canonical_symmetry
        - part_frames.${item}
        - train_steps_scale.${item}
      outs:
        - models/ndf_${item}.ckpt:
            cache: false
      metrics:
        - models/ndf_${item}.metrics.json:
            cache: false
  eval_ndf:
    foreach: ${categories}
    do:
      cmd: >-
        python -m pipelines.eval_ndf params_file=params.yaml category=${item} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/eval_ndf/${item}
      deps:
        - rndf/evaluation
        - rndf/inference
        - pipelines/eval_ndf.py
        - conf/eval_ndf.yaml
        - models/ndf_${item}.ckpt
        - ${data_root}/objects/${item}
      params:
        - profile.keypoints
      metrics:
        - models/ndf_${item}.eval.json:
            cache: false
  demos:
    # parent and child categories as in conf/task/<task>.yaml (tests/pipelines checks they agree)
    foreach:
      mug_on_rack: {parent: rack, child: mug}
      bowl_on_mug: {parent: mug, child: bowl}
      bottle_in_container: {parent: container, child: bottle}
    do:
      cmd: >-
        python -m pipelines.make_demos params_file=params.yaml task=${key} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/demos/${key}
      deps:
        - rndf/demos
        - rndf/tasks
        - rndf/sim
        - rndf/geometry.py
        - rndf/io.py
        - pipelines/make_demos.py
        - conf/task/${key}.yaml
        - ${data_root}/objects/${item.parent}
        - ${data_root}/objects/${item.child}
      params:
        - seed
        - scene
      outs:
        - ${data_root}/demos/${key}
  build_targets:
    foreach:
      mug_on_rack: {parent: rack, child: mug}
      bowl_on_mug: {parent: mug, child: bowl}
      bottle_in_container: {parent: container, child: bottle}
    do:
      cmd: >-
        python -m pipelines.build_targets params_file=params.yaml task=${key} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/build_targets/${key}
      deps:
        - rndf/inference/relation.py
        - rndf/inference/localize.py
        - rndf/inference/objective.py
        - rndf/inference/so3.py
        - rndf/demos
        - pipelines/build_targets.py
        - conf/build_targets.yaml
        - conf/task/${key}.yaml
        - models/ndf_${item.parent}.ckpt
        - models/ndf_${item.child}.ckpt
        - ${data_root}/demos/${key}
      outs:
        - models/targets_${key}.pt:
            cache: false
  build_patches:
    foreach: [mug_on_rack, bowl_on_mug, bottle_in_container]
    do:
      cmd: >-
        python -m pipelines.build_patches params_file=params.yaml task=${item} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/build_patches/${item}
      deps:
        - rndf/inference/local_registration.py
        - rndf/demos
        - pipelines/build_patches.py
        - conf/build_patches.yaml
        - conf/task/${item}.yaml
        - models/targets_${item}.pt
        - ${data_root}/demos/${item}
      outs:
        - models/patches_${item}.pt:
            cache: false
  train_ebm:
    foreach:
      mug_on_rack: {parent: rack, child: mug}
      bowl_on_mug: {parent: mug, child: bowl}
      bottle_in_container: {parent: container, child: bottle}
    do:
      cmd: >-
        python -m pipelines.train_ebm params_file=params.yaml task=${key} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/train_ebm/${key}
      deps:
        - rndf/models/ebm.py
        - rndf/models/ebm_train.py
        - rndf/data/ebm_samples.py
        - rndf/demos
        - pipelines/train_ebm.py
        - conf/train_ebm.yaml
        - conf/task/${key}.yaml
        - models/ndf_${item.parent}.ckpt
        - models/ndf_${item.child}.ckpt
        - ${data_root}/demos/${key}
      params:
        - seed
        - profile.train_ebm
      outs:
        - models/ebm_${key}.ckpt:
            cache: false
      metrics:
        - models/ebm_${key}.metrics.json:
            cache: false
  evaluate:
    # one thread: the committed 100-trial metrics were run so, two at a time on the 2 cores (DVC
    # repro runs one stage at a time: run two stages' commands side by side, then `dvc commit` them)
    matrix:
      task: [mug_on_rack, bowl_on_mug, bottle_in_container]
      pose: [upright, arbitrary, both_arbitrary]
      method: [rndf, patch_match]
    cmd: >-
      python -m pipelines.evaluate params_file=params.yaml task=${item.task} eval.pose=${item.pose} eval.method=${item.method}
      profile=${profile.name} seed=${seed} data_root=${data_root}
      eval.out_dir=metrics/evaluate/${item.task}/${item.method}_${item.pose} eval.threads=1 eval.clearance.enabled=false
      eval.local_registration.enabled=false
      hydra.run.dir=outputs/hydra/dvc/evaluate/${item.task}_${item.method}_${item.pose}
    deps:
      - rndf/evaluation
      - rndf/inference
      - rndf/baselines
      - rndf/tasks
      - pipelines/evaluate.py
      - conf/evaluate.yaml
      - conf/task/${item.task}.yaml
      - models
      - ${data_root}/demos/${item.task}
      - ${data_root}/objects
    params:
      - profile.evaluate
    outs:
      - metrics/evaluate/${item.task}/${item.method}_${item.pose}/trials.jsonl:
          cache: false
    metrics:
      - metrics/evaluate/${item.task}/${item.method}_${item.pose}/metrics.json:
          cache: false
  # R-NDF + EBM (no clearance step, no registration) on the evaluate stages' R-NDF localisations
  # (eval.predictions_from: deterministic, the same as localising again, in a fraction of the time)
  evaluate_ebm:
    matrix:
      task: [mug_on_rack, bowl_on_mug, bottle_in_container]
      pose: [upright, arbitrary, both_arbitrary]
    cmd: >-
      python -m pipelines.evaluate params_file=params.yaml task=${item.task} eval.pose=${item.pose} eval.method=rndf_ebm
      profile=${profile.name} seed=${seed} data_root=${data_root}
      eval.predictions_from=metrics/evaluate/${item.task}/rndf_${item.pose}
      eval.out_dir=metrics/evaluate/${item.task}/rndf_ebm_${item.pose} eval.threads=1 eval.clearance.enabled=false
      eval.local_registration.enabled=false
      hydra.run.dir=outputs/hydra/dvc/evaluate/${item.task}_rndf_ebm_${item.pose}
    deps:
      - rndf/evaluation
      - rndf/inference
      - rndf/models/ebm.py
      - rndf/sim
      - rndf/tasks
      - pipelines/evaluate.py
      - conf/evaluate.yaml
      - conf/task/${item.task}.yaml
      - conf/refine/${item.task}.yaml
      - models
      - ${data_root}/demos/${item.task}
      - ${data_root}/objects
      - metrics/evaluate/${item.task}/rndf_${item.pose}/trials.jsonl
    params:
      - profile.evaluate
    outs:
      - metrics/evaluate/${item.task}/rndf_ebm_${item.pose}/trials.jsonl:
          cache: false
    metrics:
      - metrics/evaluate/${item.task}/rndf_ebm_${item.pose}/metrics.json:
          cache: false
  # The methods with the clearance step (conf/evaluate.yaml eval.clearance), on the evaluate stages'
  # own R-NDF localisations (eval.predictions_from: the same trials, not localised again): R-NDF
  # (the unrefined poses) and R-NDF + EBM each followed by the clearance step.
  evaluate_clearance:
    matrix:
      task: [mug_on_rack, bowl_on_mug, bottle_in_container]
      pose: [upright, arbitrary]
    cmd: >-
      python -m pipelines.evaluate params_file=params.yaml task=${item.task} eval.pose=${item.pose} eval.method=rndf_ebm
      profile=${profile.name} seed=${seed} data_root=${data_root}
      eval.predictions_from=metrics/evaluate/${item.task}/rndf_ebm_${item.pose}
      eval.out_dir=metrics/evaluate/${item.task}/rndf_ebm_${item.pose}_clearance eval.threads=1 eval.local_registration.enabled=false eval.clearance.max_push=0.015
      hydra.run.dir=outputs/hydra/dvc/evaluate_clearance/${item.task}_${item.pose}
    deps:
      - rndf/evaluation
      - rndf/inference
      - rndf/models/ebm.py
      - rndf/sim
      - rndf/tasks
      - pipelines/evaluate.py
      - conf/evaluate.yaml
      - conf/task/${item.task}.yaml
      - conf/refine/${item.task}.yaml
      - models
      - ${data_root}/objects
      - metrics/evaluate/${item.task}/rndf_ebm_${item.pose}/trials.jsonl
    outs:
      - metrics/evaluate/${item.task}/rndf_ebm_${item.pose}_clearance/trials.jsonl:
          cache: false
    metrics:
      - metrics/evaluate/${item.task}/rndf_ebm_${item.pose}_clearance/metrics.json:
          cache: false
  evaluate_clearance_both_arbitrary:
    foreach: [mug_on_rack, bowl_on_mug, bottle_in_container]
    do:
      cmd: >-
        python -m pipelines.evaluate params_file=params.yaml task=${item} eval.pose=both_arbitrary eval.method=rndf
        profile=${profile.name} seed=${seed} data_root=${data_root}
        eval.predictions_from=metrics/evaluate/${item}/rndf_both_arbitrary
        eval.out_dir=metrics/evaluate/${item}/rndf_both_arbitrary_clearance eval.threads=1 eval.local_registration.enabled=false eval.clearance.max_push=0.015
        hydra.run.dir=outputs/hydra/dvc/evaluate_clearance/${item}_both_arbitrary
      deps:
        - rndf/evaluation
        - rndf/inference
        - rndf/sim
        - rndf/tasks
        - pipelines/evaluate.py
        - conf/evaluate.yaml
        - conf/task/${item}.yaml
        - models
        - ${data_root}/objects
        - metrics/evaluate/${item}/rndf_both_arbitrary/trials.jsonl
      outs:
        - metrics/evaluate/${item}/rndf_both_arbitrary_clearance/trials.jsonl:
            cache: false
      metrics:
        - metrics/evaluate/${item}/rndf_both_arbitrary_clearance/metrics.json:
            cache: false
  # R-NDF with the local registration of its query frames (conf/evaluate.yaml eval.local_registration,
  # the demos' patches: build_patches) and the clearance step, on the evaluate stages' localisations
  evaluate_registration:
    matrix:
      task: [mug_on_rack, bowl_on_mug, bottle_in_container]
      pose: [upright, arbitrary, both_arbitrary]
    cmd: >-
      python -m pipelines.evaluate params_file=params.yaml task=${item.task} eval.pose=${item.pose} eval.method=rndf
      profile=${profile.name} seed=${seed} data_root=${data_root} eval.local_registration.enabled=true
      eval.predictions_from=metrics/evaluate/${item.task}/rndf_${item.pose}
      eval.out_dir=metrics/evaluate/${item.task}/rndf_registration_${item.pose} eval.threads=1 eval.clearance.max_push=0.015
      hydra.run.dir=outputs/hydra/dvc/evaluate_registration/${item.task}_${item.pose}
    deps:
      - rndf/evaluation
      - rndf/inference
      - rndf/sim
      - rndf/tasks
      - pipelines/evaluate.py
      - conf/evaluate.yaml
      - conf/task/${item.task}.yaml
      - models
      - ${data_root}/objects
      - metrics/evaluate/${item.task}/rndf_${item.pose}/trials.jsonl
    params:
      - profile.evaluate
    outs:
      - metrics/evaluate/${item.task}/rndf_registration_${item.pose}/trials.jsonl:
          cache: false
    metrics:
      - metrics/evaluate/${item.task}/rndf_registration_${item.pose}/metrics.json:
          cache: false
  # R-NDF as the defaults run it (conf/evaluate.yaml and the task's config: the local registration where the
  # task turns it on, the clearance step at max_push 25 mm), on the localisations of an earlier stage's
  # trials (eval.predictions_from: the same trials, not localised again)
  evaluate_default:
    foreach:
      bowl_on_mug-upright: {task: bowl_on_mug, pose: upright, source: rndf_registration_upright}
      bowl_on_mug-arbitrary: {task: bowl_on_mug, pose: arbitrary, source: rndf_registration_arbitrary}
      bowl_on_mug-both_arbitrary: {task: bowl_on_mug, pose: both_arbitrary, source: rndf_registration_both_arbitrary}
      mug_on_rack-upright: {task: mug_on_rack, pose: upright, source: rndf_registration_upright}
      mug_on_rack-arbitrary: {task: mug_on_rack, pose: arbitrary, source: rndf_registration_arbitrary}
      mug_on_rack-both_arbitrary: {task: mug_on_rack, pose: both_arbitrary, source: rndf_registration_both_arbitrary}
      bottle_in_container-upright: {task: bottle_in_container, pose: upright, source: rndf_ebm_upright}
      bottle_in_container-arbitrary: {task: bottle_in_container, pose: arbitrary, source: rndf_ebm_arbitrary}
      bottle_in_container-both_arbitrary: {task: bottle_in_container, pose: both_arbitrary, source: rndf_both_arbitrary}
    do:
      cmd: >-
        python -m pipelines.evaluate params_file=params.yaml task=${item.task} eval.pose=${item.pose} eval.method=rndf
        profile=${profile.name} seed=${seed} data_root=${data_root}
        eval.predictions_from=metrics/evaluate/${item.task}/${item.source}
        eval.out_dir=metrics/evaluate/${item.task}/rndf_default_${item.pose} eval.threads=1
        hydra.run.dir=outputs/hydra/dvc/evaluate_default/${item.task}_${item.pose}
      deps:
        - rndf/evaluation
        - rndf/inference
        - rndf/sim
        - rndf/tasks
        - pipelines/evaluate.py
        - conf/evaluate.yaml
        - conf/task/${item.task}.yaml
        - models
        - ${data_root}/objects
        - metrics/evaluate/${item.task}/${item.source}/trials.jsonl
      params:
        - profile.evaluate
      outs:
        - metrics/evaluate/${item.task}/rndf_default_${item.pose}/trials.jsonl:
            cache: false
      metrics:
        - metrics/evaluate/${item.task}/rndf_default_${item.pose}/metrics.json:
            cache: false
  # R-NDF + EBM at the defaults: the evaluate_default stage's trials and localisations (the same sources),
  # the local registration where the task turns it on, the energy descent (eval.refine, the task's
  # refine: block), the clearance step; each trial judged before refinement too (before_refinement)
  evaluate_default_ebm:
    foreach:
      bowl_on_mug-upright: {task: bowl_on_mug, pose: upright, source: rndf_registration_upright}
      bowl_on_mug-arbitrary: {task: bowl_on_mug, pose: arbitrary, source: rndf_registration_arbitrary}
      mug_on_rack-upright: {task: mug_on_rack, pose: upright, source: rndf_registration_upright}
      mug_on_rack-arbitrary: {task: mug_on_rack, pose: arbitrary, source: rndf_registration_arbitrary}
      bottle_in_container-upright: {task: bottle_in_container, pose: upright, source: rndf_ebm_upright}
      bottle_in_container-arbitrary: {task: bottle_in_container, pose: arbitrary, source: rndf_ebm_arbitrary}
    do:
      cmd: >-
        python -m pipelines.evaluate params_file=params.yaml task=${item.task} eval.pose=${item.pose} eval.method=rndf_ebm
        profile=${profile.name} seed=${seed} data_root=${data_root}
        eval.predictions_from=metrics/evaluate/${item.task}/${item.source}
        eval.out_dir=metrics/evaluate/${item.task}/rndf_ebm_default_${item.pose} eval.threads=1
        hydra.run.dir=outputs/hydra/dvc/evaluate_default_ebm/${item.task}_${item.pose}
      deps:
        - rndf/evaluation
        - rndf/inference
        - rndf/models/ebm.py
        - rndf/sim
        - rndf/tasks
        - pipelines/evaluate.py
        - conf/evaluate.yaml
        - conf/task/${item.task}.yaml
        - conf/refine/${item.task}.yaml
        - models
        - ${data_root}/objects
        - metrics/evaluate/${item.task}/${item.source}/trials.jsonl
      params:
        - profile.evaluate
      outs:
        - metrics/evaluate/${item.task}/rndf_ebm_default_${item.pose}/trials.jsonl:
            cache: false
      metrics:
        - metrics/evaluate/${item.task}/rndf_ebm_default_${item.pose}/metrics.json:
            cache: false
  evaluate_clearance_patch_match:
    # Patch Match upright followed by the clearance step (registration again: no localisations to reuse)
    foreach: [mug_on_rack, bowl_on_mug, bottle_in_container]
    do:
      cmd: >-
        python -m pipelines.evaluate params_file=params.yaml task=${item} eval.pose=upright eval.method=patch_match
        profile=${profile.name} seed=${seed} data_root=${data_root}
        eval.out_dir=metrics/evaluate/${item}/patch_match_upright_clearance eval.threads=1 eval.clearance.max_push=0.015
        hydra.run.dir=outputs/hydra/dvc/evaluate_clearance/${item}_patch_match_upright
      deps:
        - rndf/evaluation
        - rndf/inference
        - rndf/baselines
        - rndf/sim
        - rndf/tasks
        - pipelines/evaluate.py
        - conf/evaluate.yaml
        - conf/task/${item}.yaml
        - ${data_root}/demos/${item}
        - ${data_root}/objects
      params:
        - profile.evaluate
      outs:
        - metrics/evaluate/${item}/patch_match_upright_clearance/trials.jsonl:
            cache: false
      metrics:
        - metrics/evaluate/${item}/patch_match_upright_clearance/metrics.json:
            cache: false
  ablation:
    foreach: [mug_on_rack, bowl_on_mug, bottle_in_container]
    do:
      cmd: >-
        python -m pipelines.ablation params_file=params.yaml task=${item} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/ablation/${item}
      deps:
        - rndf/evaluation
        - rndf/inference
        - rndf/models/ebm.py
        - pipelines/ablation.py
        - pipelines/build_targets.py
        - pipelines/evaluate.py
        - conf/ablation.yaml
        - conf/refine/${item}.yaml
        - models
        - ${data_root}/demos/${item}
        - ${data_root}/objects
        # the release targets' localisations (conf/ablation.yaml release_localisations)
        - metrics/evaluate/${item}/rndf_ebm_upright/trials.jsonl
        - metrics/evaluate/${item}/rndf_ebm_arbitrary/trials.jsonl
      params:
        - profile.ablation
      outs:
        - metrics/ablation/${item}/runs:
            cache: false
        - metrics/ablation/${item}/table.md:
            cache: false
      metrics:
        - metrics/ablation/${item}/ablation.json:
            cache: false
      plots:
        - metrics/ablation/${item}/ablation.csv:
            cache: false
            x: variant
            y: success_rate
