# Default pipeline: tuned for accuracy per minute of CPU (goal: max test error <= 5 mm over the
# paper's training region, training <= 10 minutes on 2 cores; measured results in docs/pipeline.md).
#
# What differs from the paper (pipelines/paper.yaml) and why:
# - one joint network for all reference points (4x fewer weights to evaluate than 4 networks);
# - inputs are the squared cable lengths, which are nearly linear in the reference-point positions,
#   plus a degree-4 polynomial skip term started at its least-squares fit: the polynomial alone gets
#   to a few mm, and the MLP learns what it misses;
# - 200,000 training poses in a box 5 % larger than the workspace (the largest errors are at the
#   workspace boundary; the test box is the workspace itself), Adam with a cosine schedule, the
#   epoch with the smallest validation maximum kept, early stopping.
# These values are also the built-in defaults (cdprkit/pipeline/params.py); a test keeps them equal.
name: default
description: "joint MLP + degree-4 polynomial skip on squared lengths; <= 5 mm goal in <= 10 min on 2 cores"
sample:
  seed: 0
  train: 200000
  test: 60000
  region: null
  train_expand: 0.05
train:
  seed: 0
  networks: joint
  hidden: [128, 128, 128]
  activation: tanh
  features: squared
  skip_degree: 4
  residual_init_scale: 0.1
  optimizer: adam
  learning_rate: 0.001
  momentum: 0.0
  weight_decay: 0.0
  batch_size: 512
  epochs: 40
  schedule: cosine
  warmup_epochs: 1.0
  final_lr_fraction: 0.003
  loss_power: 2.0
  validation_fraction: 0.05
  monitor: val_max
  early_stopping_patience: 10
calibrate:
  margin: 0.25
  margin_mode: relative
  histogram_bins: 60
bundle:
  lm_iterations: 20
  lm_damping: 0.001
  generate_c: true
