# The paper's settings (Schmidt, Mueller, Pott, section 3.1): one network per reference point,
# 8 x 70 x 70 x 70 x 70 x 3 each, 800 epochs, 100,000 poses split 40,000 train / 60,000 test in the
# workspace (IPAnema 3: 6 x 5 x 4 m, +-20 deg), normalised cable lengths in, positions out.
#
# Deviations, because the paper's trainer (RSNNS "Std_Backpropagation", per-pattern updates,
# learning rate 0.2, logistic units) cannot be reproduced as such here: 40,000 x 800 per-pattern
# updates per network take hours in torch on 2 cores, and plain SGD with mini-batches did not move
# off the mean in our trials (4 logistic layers deep). So: logistic hidden units as in RSNNS, but
# Adam (lr 1e-3, constant: no schedule, as the paper names none) on mini-batches of 128, and no
# validation split or early stopping (the weights after epoch 800 are kept, as in the paper).
name: paper
description: "paper section 3.1: 4 networks 8x70x70x70x70x3, 800 epochs, 40k/60k poses"
sample:
  seed: 0
  train: 40000
  test: 60000
  region: null
  train_expand: 0.0
train:
  seed: 0
  networks: per_point
  hidden: [70, 70, 70, 70]
  activation: logistic
  features: lengths
  skip_degree: 0
  optimizer: adam
  learning_rate: 0.001
  batch_size: 128
  epochs: 800
  schedule: constant
  warmup_epochs: 0.0
  loss_power: 2.0
  validation_fraction: 0.0
  early_stopping_patience: null
refine:
  enabled: false   # fixed sizes: no second pass
calibrate:
  margin: 0.25
  margin_mode: relative
  bound: uniform
  histogram_bins: 60
bundle:
  lm_iterations: 20
  lm_damping: 0.001
  generate_c: true
