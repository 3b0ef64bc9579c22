# Quick pipeline: trains in seconds on 2 cores, for tests and the demo. Not for real use: the
# bound it calibrates is much wider than the default pipeline's.
name: quick
description: "small sample and network, for tests and demos (well under a minute on 2 cores)"
sample:
  seed: 0
  train: 6000
  test: 4000
  train_expand: 0.05
train:
  seed: 0
  networks: joint
  hidden: [32, 32]
  activation: tanh
  features: squared
  skip_degree: 2
  optimizer: adam
  learning_rate: 0.002
  batch_size: 256
  epochs: 8
  schedule: cosine
  warmup_epochs: 0.5
  validation_fraction: 0.1
  monitor: val_max
  early_stopping_patience: 4
refine:
  enabled: false   # fixed sizes: no second pass
calibrate:
  margin: 0.25
  margin_mode: relative
  bound: uniform
  histogram_bins: 40
bundle:
  lm_iterations: 20
  lm_damping: 0.001
  generate_c: true
