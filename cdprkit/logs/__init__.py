"""MCAP log I/O: cable lengths in (`read_cable_lengths`), poses out (`PoseLogWriter`), and
synthetic logs (`simulate_log`), whole logs solved (`solve_log`). Formats and topics: docs/logs.md."""

from .reader import CableLengthLog, Sample, read_cable_lengths
from .simulate import SimulationReport, Trajectory, simulate_log
from .solve import SolveLogSummary, solve_log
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
    "SimulationReport",
    "SolveLogSummary",
    "TF_TOPIC",
    "TRUE_POSE_TOPIC",
    "Trajectory",
    "read_cable_lengths",
    "simulate_log",
    "solve_log",
]
