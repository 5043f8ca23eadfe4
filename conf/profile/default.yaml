# Sized for the 2-core CPU this project is developed on.
name: default
objects: {n_train: 40, n_test: 10, visual_segments: 48, collision_segments: 16}
sdf: {n_points: 100000, near_fraction: 0.5}
ndf_data: {n_samples: 1500, n_test_samples: 100, shard_size: 250, n_points: 1000, n_query: 1500, image_width: 320, image_height: 240}
