# Default pipeline: tuned for accuracy per minute of CPU (goal: max test error <= 5 mm over the
# paper's training region, training <= 10 minutes on 2 cores; measured results in docs/pipeline.md).
#
# What differs from the paper (pipelines/paper.yaml) and why:
# - inputs are the squared cable lengths, which are nearly linear in the reference-point positions,
#   and the model is a degree-5 polynomial in them (1287 monomials), fitted by least squares in
#   float64 with 2 Lawson reweightings towards the smallest maximum error (the bound is set by the
#   maximum), and frozen, plus a small MLP trained on what the polynomial misses. The polynomial is
#   where the accuracy comes from: on IPAnema 3 it alone reaches a test maximum of ~1.6 mm in
#   ~15 s, while an MLP of the paper's kind needs minutes to get to several cm (docs/pipeline.md).
#   The MLP residual stage is kept (for robots where the polynomial is not enough) but stops early
#   after 3 epochs without a better validation maximum, keeping epoch 0 (the polynomial) if it
#   never helps;
# - one joint network for all reference points (4x fewer weights to evaluate than 4 networks);
# - 200,000 training poses in a box 5 % larger than the workspace (the largest errors are at the
#   workspace boundary; the test box is the workspace itself), Adam with a cosine schedule.
# These values are also the built-in defaults (cdprkit/pipeline/params.py); a test keeps them equal.
name: default
description: "degree-5 least-squares polynomial in squared lengths + residual MLP; <= 5 mm goal in <= 10 min on 2 cores"
sample:
  seed: 0
  train: 200000
  test: 60000
  region: null
  train_expand: 0.05
train:
  seed: 0
  networks: joint
  hidden: [64, 64]
  activation: tanh
  features: squared
  skip_degree: 5
  skip_reweightings: 2
  residual_init_scale: 0.0
  optimizer: adam
  learning_rate: 0.001
  momentum: 0.0
  weight_decay: 0.0
  batch_size: 512
  epochs: 30
  schedule: cosine
  warmup_epochs: 1.0
  final_lr_fraction: 0.003
  loss_power: 2.0
  validation_fraction: 0.05
  monitor: val_max
  early_stopping_patience: 3
calibrate:
  margin: 0.25
  margin_mode: relative
  bound: uniform
  histogram_bins: 60
bundle:
  lm_iterations: 20
  lm_damping: 0.001
  generate_c: true
