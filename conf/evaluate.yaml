# python -m pipelines.evaluate task=mug_on_rack method=rndf eval.pose=upright eval.n_trials=20 eval.seed=123 \
#   eval.out_dir=DIR           # method: a preset of conf/method/ (rndf, rndf_ebm, patch_match, pose_regression, oracle)
defaults:
  - config
  - task: mug_on_rack
  - eval/localize: frames   # frames (inits from the predicted object frame) | random (the paper's random inits)
  # the settings dataclasses these nodes start from (rndf/config_store.py; docs/configuration.md, "Structured configs")
  - /schema/refine@eval.refine
  - /schema/patch_match@eval.patch_match
  - /schema/clearance@eval.clearance
  - /schema/local_registration@eval.local_registration
  - /schema/segmentation@eval.segmentation
  - /schema/candidates@eval.candidates
  - /schema/robot@eval.robot
  - /schema/grasp@eval.grasp
  - _self_
  # the task's test-time refinement settings (conf/refine/<task>.yaml), merged into eval.refine
  - optional refine: ${task}
  # the method (conf/method/<name>.yaml): sets eval.method and whatever else the method needs
  - method: rndf

objects_dir: ${objects.out_dir}
eval:
  pose: upright           # upright | arbitrary | both_arbitrary
  n_trials: ${profile.evaluate.n_trials}
  trials: null            # START:END: judge trials START..END-1 only (a shard; python -m rndf.evaluation.shards merges them)
  seed: 123
  split: test             # procedural instances used (unless task.<role>.mesh_dir is set); val for every choice
  out_dir: ${per_job:outputs/evaluate/${task.name}/${eval.method}_${eval.pose}}   # multirun: per job
  parent_checkpoint: models/ndf_${oc.select:task.parent.ndf,${task.parent.category}}.ckpt
  child_checkpoint: models/ndf_${oc.select:task.child.ndf,${task.child.category}}.ckpt
  targets: models/targets_${task.name}.pt
  ebm: models/ebm_${task.name}.ckpt          # rndf_ebm: the relation energy (pipelines.train_ebm)
  pose_regression: models/pose_regression_${task.name}.ckpt   # pose_regression: the regressor (pipelines.train_pose_regression)
  # rndf_ebm: energy descent after R-NDF (rndf.inference.refine.RefineSettings); max_step_*: a trust
  # region per step (m, rad) in place of the energy's trained bounds (conf/refine/<task>.yaml sets each
  # task's own, chosen on its train trials: docs/ebm.md, "At evaluation")
  refine: {gain_scale: 0.25, dof: rigid}
  demos_dir: ${data_root}/demos/${task.name}
  # localize: the group eval/localize (conf/eval/localize/): frames (the default) or random
  # patch_match: the baseline's registration (rndf.baselines.patch_match.PatchMatchSettings; ransac seeded:
  # the same trial and seed give the same coarse pose; open3d: parallel threads, not reproducible, isl-org/Open3D#7475)
  # clearance: the final step of every method but the oracle (rndf.settings.ClearanceStep):
  # the shortest push (step 1 mm, up to max_push) that leaves the child's and the parent's observed points
  # `clearance` outside each other, the insides told from the depth views (docs/relational.md, "The clearance step")
  # after the localisations: the query frames registered onto the clouds by the demos' patches around them
  # (rndf.settings.RegistrationStep; on where the task's config says `local_registration: true`:
  # bowl_on_mug, mug_on_rack; docs/relational.md, "Local registration of the query frames")
  local_registration: {enabled: "${oc.select:task.local_registration,false}", patches: "models/patches_${task.name}.pt"}
  # what the method observes (rndf/evaluation/observation.py): segmented (a cloud per object from the
  # simulator's masks) or scene (the fused depth of the whole scene, table included, segmented by
  # rndf.perception: the table plane, the workspace crop, DBSCAN, roles by the relation's localisation loss)
  # several placements (rndf.settings.CandidateSettings): the task's `candidates` (mug_on_multi_rack:
  # the parent's frame inits spun about its up axis, the best distinct minima kept and recorded)
  candidates: {k: "${oc.select:task.candidates.k,1}", spin_deg: "${oc.select:task.candidates.spin_deg,[]}"}
  observation: segmented
  # how the prediction is carried out (rndf/evaluation/execution.py): teleport (the child put at T_B and
  # released), robot (the Panda grasps it, carries it through the demos' approach waypoint, releases it),
  # grasp (the grasp alone: lifted and held for robot.hold_steps); robot and grasp need eval.pose=upright
  execution: teleport
  grasps: models/grasps_${task.name}.pt      # robot, grasp: the child's grasp target (pipelines.build_grasps)
  # robot: the Panda (rndf.settings.RobotSettings); grasp: localising grasps (rndf.settings.GraspSettings)
  distractors: 0          # scene: other objects on the table (the eval split's instances of the categories neither role has)
  # segmentation (scene): rndf.perception.segment.SegmentationConfig
  predictions_from: null  # an rndf / rndf_ebm run dir of the same setting: its localisations are taken, not redone
  threads: 2
  device: auto            # the localisation's torch device: auto (a CUDA GPU when there is one, else cpu), cpu, cuda[:N]
  workers: 1              # judge the trials in this many processes (threads // workers torch threads each; same records)
  resume: true            # a killed run (or a longer one) takes the trials in out_dir/trials.partial.jsonl of the same setting
  record: false           # per-trial recordings under out_dir/recordings/ (trial_NNNN.rrd / .mcap)
  record_formats: [rrd, mcap]   # Rerun optimisation trace, MCAP rollout (Foxglove schemas)
  record_every: 5         # .rrd: log every k-th optimisation iteration (bounds the file size)
  record_sim_every: 10    # .mcap: log the poses every k-th physics step of the success check
