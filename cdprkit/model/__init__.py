"""The model layer: a robot's geometry (immutable, from YAML), rotations, pose sampling, and the
reference points with their conversion matrix. Everything else builds on it."""
