# How the release NDFs (models/ndf_<c>.ckpt; docs/ndf.md, "Release checkpoints") are trained, in
# phases (rndf/models/phases.py; `pipelines.train_ndf recipe=release` replays one category's): a
# scratch run, warm restarts of it to a longer cosine (resume: the same run, a new max_steps), and
# fine-tunes of the file before (init_from: a fresh optimiser). max_steps is x train_steps_scale
# (conf/config.yaml); stop_at_step (a trainer step, not scaled) ends a phase before the end of its
# schedule, where the release file's run ended. The overrides are those the release files were
# trained with, but for the mug's part_descriptor_weight (see its last phase);
# tests/models/test_release_recipe.py checks the last phase of each file of the chain against the
# config that file embeds, and the steps it records (the warm restarts inside one file leave no
# config of their own).
release_phases:
  rack:
    - {start: scratch, overrides: [profile.train_ndf.max_steps=2400]}
    - {start: resume, overrides: [profile.train_ndf.max_steps=4800]}
    - {start: resume, overrides: [profile.train_ndf.max_steps=7200, profile.train_ndf.stop_at_step=6424]}
  bottle:
    - {start: scratch, overrides: [profile.train_ndf.max_steps=2400]}
    - {start: init_from, overrides: [profile.train_ndf.lr=0.0005, profile.train_ndf.warmup_steps=100, profile.train_ndf.max_steps=1800]}
  bowl:
    - {start: scratch, overrides: []}
    - {start: init_from, overrides: [profile.train_ndf.lr=0.0005, profile.train_ndf.warmup_steps=100, profile.train_ndf.max_steps=800]}
  mug:
    - {start: scratch, overrides: [profile.train_ndf.max_steps=3600, profile.train_ndf.stop_at_step=3000]}
    - {start: resume, overrides: [profile.train_ndf.max_steps=2400]}
    - {start: resume, overrides: [profile.train_ndf.max_steps=3600]}
    # trained with part_descriptor_weight=30; the release file says 10, chosen on mug_on_rack's and bowl_on_mug's
    # train trials (docs/ndf.md, "Release checkpoints"). The weight is read only where descriptors are
    # computed (NDF.descriptors_from), never in training, so the trained weights are the same either way.
    - {start: init_from, overrides: [profile.train_ndf.lr=0.0005, profile.train_ndf.warmup_steps=100, profile.train_ndf.max_steps=1400,
                                     model.part_head=3, model.part_offset=true, model.part_descriptor_weight=10, profile.train_ndf.part_weight=1.0]}
  container:
    - {start: scratch, overrides: []}
    - {start: init_from, overrides: [profile.train_ndf.lr=0.0005, profile.train_ndf.warmup_steps=100, profile.train_ndf.max_steps=1300,
                                     profile.train_ndf.stop_at_step=2432]}
    - {start: init_from, overrides: [profile.train_ndf.lr=0.0005, profile.train_ndf.warmup_steps=100, profile.train_ndf.max_steps=1500]}
    - {start: init_from, overrides: [profile.train_ndf.lr=0.0005, profile.train_ndf.warmup_steps=100, profile.train_ndf.max_steps=1250,
                                     model.part_head=1, model.part_offset=true, model.part_descriptor_weight=30, profile.train_ndf.part_weight=1.0]}
