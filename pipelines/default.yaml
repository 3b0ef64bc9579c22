# Default pipeline: sized to the design (goal: max test error <= 5 mm over the workspace, training
# <= 10 minutes and 4 GB on 2 cores; measured results in docs/pipeline.md).
#
# Fields set to `auto` are chosen by cdprkit/train/sizing.py from the design (number of cables,
# reference points) and the `sizing` budget, and `cdprkit train` prints each choice and why. On an
# 8-cable robot (IPAnema 3) they come out as: a degree-6 polynomial (3003 monomials), 136,000
# training and 41,000 test poses, a 64 x 64 MLP, 30 epochs; on 10 cables degree 5,
# on 12 cables degree 4 (1820 monomials), on 16 cables degree 3 (docs/pipeline.md, "Sizing").
#
# What differs from the paper (pipelines/paper.yaml) and why:
# - inputs are the squared cable lengths, which are nearly linear in the reference-point positions
#   (or the plain lengths where a pilot fit does better: suspended robots), and the model is a
#   polynomial in them, fitted by least squares in float64 with 2 Lawson
#   reweightings towards the smallest maximum error (the bound is set by the maximum), and frozen,
#   plus a small MLP trained on what the polynomial misses. The polynomial is where the accuracy
#   comes from: on IPAnema 3 it alone reaches a test maximum of ~1.6 mm in ~15 s, while an MLP of
#   the paper's kind needs minutes to get to several cm (docs/pipeline.md). The MLP residual stage
#   stops early after 3 epochs without a better validation maximum, keeping epoch 0 (the
#   polynomial) if it never helps;
# - one joint network for all reference points (4x fewer weights to evaluate than 4 networks);
# - training poses in a box 5 % larger than the workspace (the largest errors are at the
#   workspace boundary; the test box is the workspace itself), Adam with a cosine schedule.
# - a second pass (refine) where the held-out maximum error exceeds 1 % of the platform radius and the
#   budget has time left: more samples in the worst cells, a higher degree or a longer MLP
#   (cdprkit/train/refine.py says which first, and `cdprkit train` prints what it chose and why).
# These values are also the built-in defaults (cdprkit/train/params.py); a test keeps them equal.
name: default
description: "least-squares polynomial in squared lengths + residual MLP, sized to the design; <= 10 min and 4 GB on 2 cores"
sample:
  seed: 0
  train: auto
  test: auto
  region: null
  train_expand: 0.05
train:
  seed: 0
  networks: joint
  hidden: auto
  activation: tanh
  features: auto
  skip_degree: auto
  skip_reweightings: 2
  residual_init_scale: 0.0
  optimizer: adam
  learning_rate: 0.001
  momentum: 0.0
  weight_decay: 0.0
  batch_size: 512
  epochs: auto
  schedule: cosine
  warmup_epochs: 1.0
  final_lr_fraction: 0.003
  loss_power: 2.0
  validation_fraction: 0.05
  monitor: val_max
  early_stopping_patience: 3
refine:
  enabled: true
  target: 0.01
  poses: 10000
  cells: 3
  concentration: 2.0
  seed: 1
calibrate:
  margin: 0.25
  margin_mode: relative
  bound: uniform
  histogram_bins: 60
  cells: auto
  cell_min_poses: 200
bundle:
  lm_iterations: 20
  lm_damping: 0.001
  generate_c: true
sizing:
  training_seconds: 450.0
  memory_gb: 3.0
