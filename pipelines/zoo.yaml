# Zoo pipeline: the default pipeline's rules (every size `auto`, chosen from the design) with a 15 s
# training budget instead of 450 s, so that every design in geometries/ trains in a minute or two on
# this 2-core machine for tests/benchmarks/bench_designs.py. The bounds it calibrates are wider than
# the default pipeline's; docs/pipeline.md ("Robot zoo") says which pipeline each figure used.
name: zoo
description: "default rules (sized to the design) with a 15 s training budget, for the robot-zoo benchmark"
sizing:
  training_seconds: 15.0
bundle:
  generate_c: false
