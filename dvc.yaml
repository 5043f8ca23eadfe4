# The graph: per object set objects (params `object_sets`: the categories and their variants); per
# category sdf -> ndf_data -> train_ndf -> eval_ndf; per task (params
# `tasks`, conf/config.yaml) demos -> build_targets -> build_patches -> train_ebm; the evaluation
# matrix task x pose x method (params `evaluation`); the report last. Commands run with the
# project's virtual environment active (`source .venv/bin/activate`). params.yaml is generated from
# conf/ (pipelines.export_params); `dvc exp run -S profile=quick` recomposes it through DVC's Hydra
# integration.
stages:
  objects:
    foreach: ${object_sets}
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
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/train_ndf/${item}
      deps:
        - rndf/models/ndf.py
        - rndf/models/vn.py
        - rndf/models/lit.py
        - rndf/models/train.py
        - rndf/models/checkpoint.py
        - rndf/data/ndf_dataset.py
        - pipelines/train_ndf.py
        - conf/train_ndf.yaml
        - conf/category/${item}.yaml
        - conf/ndf/${item}.yaml
        - conf/ndf/label_free.yaml
        - ${data_root}/ndf_data/${item}
      params:
        - seed
        - model
        - profile.train_ndf
      outs:
        - models/ndf_${item}.ckpt:
            cache: false
      metrics:
        - models/ndf_${item}.metrics.json:
            cache: false
      plots:    # the run's training and validation curves (rndf/models/curves.py)
        - models/ndf_${item}.train.csv:
            cache: false
            x: step
            y: train/loss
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
    foreach: ${tasks}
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
    foreach: ${tasks}
    do:
      # the relation's target descriptors, then the child's grasp target (the robot's)
      cmd: >-
        python -m pipelines.build_targets params_file=params.yaml task=${key} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/build_targets/${key} &&
        python -m pipelines.build_grasps params_file=params.yaml task=${key} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/build_grasps/${key}
      deps:
        - rndf/inference/relation.py
        - rndf/inference/localize.py
        - rndf/inference/objective.py
        - rndf/inference/so3.py
        - rndf/robot/grasp.py
        - rndf/demos
        - pipelines/build_targets.py
        - pipelines/build_grasps.py
        - conf/build_targets.yaml
        - conf/build_grasps.yaml
        - conf/task/${key}.yaml
        - models/ndf_${item.parent_ndf}.ckpt
        - models/ndf_${item.child_ndf}.ckpt
        - ${data_root}/demos/${key}
        - ${data_root}/objects/${item.child}
      params:
        - seed
      outs:
        - models/targets_${key}.pt:
            cache: false
        - models/grasps_${key}.pt:
            cache: false
  build_patches:
    foreach: ${tasks}
    do:
      cmd: >-
        python -m pipelines.build_patches params_file=params.yaml task=${key} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/build_patches/${key}
      deps:
        - rndf/inference/local_registration.py
        - rndf/demos
        - pipelines/build_patches.py
        - conf/build_patches.yaml
        - conf/task/${key}.yaml
        - models/targets_${key}.pt
        - ${data_root}/demos/${key}
      outs:
        - models/patches_${key}.pt:
            cache: false
  train_ebm:
    foreach: ${tasks}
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
        - models/ndf_${item.parent_ndf}.ckpt
        - models/ndf_${item.child_ndf}.ckpt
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
      plots:
        - models/ebm_${key}.train.csv:
            cache: false
            x: step
            y: train/loss
  train_pose_regression:
    foreach: ${tasks}
    do:
      cmd: >-
        python -m pipelines.train_pose_regression params_file=params.yaml task=${key} profile=${profile.name}
        seed=${seed} data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/train_pose_regression/${key}
      deps:
        - rndf/baselines/pose_regression.py
        - rndf/baselines/pose_regression_train.py
        - rndf/data/ebm_samples.py
        - rndf/demos
        - pipelines/train_pose_regression.py
        - conf/train_pose_regression.yaml
        - conf/task/${key}.yaml
        - models/ndf_${item.parent_ndf}.ckpt
        - models/ndf_${item.child_ndf}.ckpt
        - ${data_root}/demos/${key}
      params:
        - seed
        - profile.train_pose_regression
      outs:
        - models/pose_regression_${key}.ckpt:
            cache: false
      metrics:
        - models/pose_regression_${key}.metrics.json:
            cache: false
      plots:
        - models/pose_regression_${key}.train.csv:
            cache: false
            x: step
            y: train/chamfer
  # The learned methods (conf/method/<name>.yaml) on the test split, one thread per cell (two cells
  # side by side on 2 cores: DVC repro runs one stage at a time, so scripts/matrix.sh runs the
  # commands two at a time and `dvc commit`s them). The NDFs reach a cell through the task's
  # targets: they record the NDFs' sha256 and a Relation refuses any other NDF.
  evaluate:
    matrix:
      task: ${tasks}
      pose: ${evaluation.poses}
      method: ${evaluation.methods}
    cmd: >-
      python -m pipelines.evaluate params_file=params.yaml task=${item.task} eval.pose=${item.pose} method=${item.method}
      profile=${profile.name} data_root=${data_root} eval.threads=1
      eval.out_dir=metrics/matrix/${item.task}/${item.pose}/${item.method}
      hydra.run.dir=outputs/hydra/dvc/evaluate/${item.task}/${item.pose}/${item.method}
    deps:
      - rndf/evaluation
      - rndf/inference
      - rndf/models
      - rndf/sim
      - rndf/tasks
      - pipelines/evaluate.py
      - conf/evaluate.yaml
      - conf/eval
      - conf/method/${item.method}.yaml
      - conf/task/${item.task}.yaml
      - conf/refine/${item.task}.yaml
      - models/targets_${item.task}.pt
      - models/patches_${item.task}.pt
      - models/ebm_${item.task}.ckpt
      - ${data_root}/objects
    params:
      - profile.evaluate
      - scene
    outs:
      - metrics/matrix/${item.task}/${item.pose}/${item.method}/trials.jsonl:
          cache: false
      - metrics/matrix/${item.task}/${item.pose}/${item.method}/table.md:
          cache: false
    metrics:
      - metrics/matrix/${item.task}/${item.pose}/${item.method}/metrics.json:
          cache: false
  # The reference methods: the true poses (the harness's ceiling) and Patch Match (the demos'
  # clouds registered onto the observed ones); they read no NDF, target or energy.
  evaluate_reference:
    matrix:
      task: ${tasks}
      pose: ${evaluation.poses}
      method: ${evaluation.reference_methods}
    cmd: >-
      python -m pipelines.evaluate params_file=params.yaml task=${item.task} eval.pose=${item.pose} method=${item.method}
      profile=${profile.name} data_root=${data_root} eval.threads=1
      eval.out_dir=metrics/matrix/${item.task}/${item.pose}/${item.method}
      hydra.run.dir=outputs/hydra/dvc/evaluate/${item.task}/${item.pose}/${item.method}
    deps:
      - rndf/evaluation
      - rndf/baselines
      - rndf/inference/clearance.py
      - rndf/sim
      - rndf/tasks
      - pipelines/evaluate.py
      - conf/evaluate.yaml
      - conf/method/${item.method}.yaml
      - conf/task/${item.task}.yaml
      - ${data_root}/demos/${item.task}
      - ${data_root}/objects
    params:
      - profile.evaluate
      - scene
    outs:
      - metrics/matrix/${item.task}/${item.pose}/${item.method}/trials.jsonl:
          cache: false
      - metrics/matrix/${item.task}/${item.pose}/${item.method}/table.md:
          cache: false
    metrics:
      - metrics/matrix/${item.task}/${item.pose}/${item.method}/metrics.json:
          cache: false
  # The Pose Regression baseline (R-NDF supp. A5.3) on the test split. The NDF encoders reach a cell through
  # the regressor: it records their sha256 and the predictor refuses any other NDF.
  evaluate_pose_regression:
    matrix:
      task: ${tasks}
      pose: ${evaluation.poses}
    cmd: >-
      python -m pipelines.evaluate params_file=params.yaml task=${item.task} eval.pose=${item.pose} method=pose_regression
      profile=${profile.name} data_root=${data_root} eval.threads=1
      eval.out_dir=metrics/matrix/${item.task}/${item.pose}/pose_regression
      hydra.run.dir=outputs/hydra/dvc/evaluate/${item.task}/${item.pose}/pose_regression
    deps:
      - rndf/evaluation
      - rndf/baselines/pose_regression.py
      - rndf/inference/clearance.py
      - rndf/models/ndf.py
      - rndf/models/checkpoint.py
      - rndf/sim
      - rndf/tasks
      - pipelines/evaluate.py
      - conf/evaluate.yaml
      - conf/method/pose_regression.yaml
      - conf/task/${item.task}.yaml
      - models/pose_regression_${item.task}.ckpt
      - ${data_root}/objects
    params:
      - profile.evaluate
      - scene
    outs:
      - metrics/matrix/${item.task}/${item.pose}/pose_regression/trials.jsonl:
          cache: false
      - metrics/matrix/${item.task}/${item.pose}/pose_regression/table.md:
          cache: false
    metrics:
      - metrics/matrix/${item.task}/${item.pose}/pose_regression/metrics.json:
          cache: false
  ablation:
    foreach: ${tasks}
    do:
      cmd: >-
        python -m pipelines.ablation params_file=params.yaml task=${key} profile=${profile.name} seed=${seed}
        data_root=${data_root} hydra.run.dir=outputs/hydra/dvc/ablation/${key}
      deps:
        - rndf/evaluation
        - rndf/inference
        - rndf/models
        - pipelines/ablation.py
        - pipelines/build_targets.py
        - pipelines/evaluate.py
        - conf/ablation.yaml
        - conf/build_targets.yaml
        - conf/evaluate.yaml
        - conf/refine/${key}.yaml
        - models/ndf_${item.parent_ndf}.ckpt
        - models/ndf_${item.child_ndf}.ckpt
        - models/targets_${key}.pt
        - models/ebm_${key}.ckpt
        - ${data_root}/demos/${key}
        - ${data_root}/objects
        # the release targets' localisations (conf/ablation.yaml release_localisations)
        - metrics/matrix/${key}/upright/rndf/trials.jsonl
        - metrics/matrix/${key}/arbitrary/rndf/trials.jsonl
      params:
        - profile.ablation
      outs:
        - metrics/ablation/${key}/runs:
            cache: false
        - metrics/ablation/${key}/table.md:
            cache: false
      metrics:
        - metrics/ablation/${key}/ablation.json:
            cache: false
  report:
    cmd: python -m pipelines.report hydra.run.dir=outputs/hydra/dvc/report
    deps:
      - rndf/evaluation/report.py
      - rndf/evaluation/report_plots.py
      - rndf/config_reference.py
      - pipelines/report.py
      - conf
      - metrics/matrix
      - metrics/speed
      - metrics/ablation
      - models/ndf_mug.eval.json
      - models/ndf_bowl.eval.json
      - models/ndf_bottle.eval.json
      - models/ndf_rack.eval.json
      - models/ndf_container.eval.json
    outs:
      - docs/results.md:
          cache: false
      - docs/configuration.md:
          cache: false
      - docs/img:
          cache: false
      - metrics/plots:
          cache: false
# dvc plots show: success with its 95 % interval per cell (the custom template .dvc/plots/interval_bars.json),
# the ablation, the NDFs' keypoint-transfer errors; the report stage writes the CSVs
plots:
  - metrics/plots/success.csv:
      template: interval_bars
      x: success
      y: cell
      x_label: success (%), test split
      y_label: task / pose / method
  - metrics/plots/ablation.csv:
      template: interval_bars
      x: success
      y: cell
      x_label: success (%)
      y_label: task / pose / variant
  - metrics/plots/keypoint_gate.csv:
      template: bar_horizontal
      x: median_cm
      y: frame
      x_label: median keypoint-transfer error (cm), validation split
      y_label: category / frame
