"""MCAP log I/O: cable lengths in (`read_cable_lengths`), poses out (`PoseLogWriter`). Depends on the
model layer only; solving a whole log is `cdprkit.apps.solve_log`. Formats and topics: docs/logs.md."""

from .reader import CableLengthLog, Sample, read_cable_lengths
from .writer import (
    FORMATS,
    JOINT_STATES_TOPIC,
    POSE_TOPIC,
    SCENE_TOPIC,
    STATUS_TOPIC,
    TF_TOPIC,
    TRUE_POSE_TOPIC,
    PoseLogWriter,
)

__all__ = [
    "CableLengthLog",
    "FORMATS",
    "JOINT_STATES_TOPIC",
    "POSE_TOPIC",
    "PoseLogWriter",
    "SCENE_TOPIC",
    "STATUS_TOPIC",
    "Sample",
    "TF_TOPIC",
    "TRUE_POSE_TOPIC",
    "read_cable_lengths",
]
