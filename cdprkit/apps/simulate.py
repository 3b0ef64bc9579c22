"""A synthetic log to try cdprkit without a robot: a smooth trajectory and its cable lengths."""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import LogError
from ..model.geometry import Geometry, Workspace
from ..model.rotations import quaternion_from_rotation, rotation_xyz
from ..io import schemas
from ..io.cdr import JointStateEncoder, PoseStampedEncoder
from ..io.writer import JOINT_STATES_TOPIC, TRUE_POSE_TOPIC, McapOutput

SIM_FORMATS = ("ros2", "json")
START_TIME_NS = 1_704_067_200 * 10**9  # 2024-01-01T00:00:00Z: a fixed epoch keeps logs reproducible
BATCH = 4096


@dataclass(frozen=True)
class Trajectory:
    """Per pose coordinate (x, y, z, a, b, c): a sum of sinusoids, normalised to [-1, 1] and
    mapped into `margin` of the workspace box, so the trajectory never leaves the box."""

    workspace: Workspace
    amplitudes: np.ndarray  # (6, K), positive, each row sums to 1
    frequencies: np.ndarray  # (6, K), Hz
    phases: np.ndarray  # (6, K), rad
    margin: float = 0.9

    @classmethod
    def random(cls, workspace: Workspace, seed: int = 0, components: int = 3, max_frequency: float = 0.2) -> "Trajectory":
        rng = np.random.default_rng(seed)
        amplitudes = rng.uniform(0.2, 1.0, (6, components))
        amplitudes /= amplitudes.sum(axis=1, keepdims=True)
        frequencies = rng.uniform(0.1, 1.0, (6, components)) * max_frequency
        phases = rng.uniform(0, 2 * np.pi, (6, components))
        return cls(workspace, amplitudes, frequencies, phases)

    def at(self, t) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, 3) and XYZ angles (N, 3, radians) at times t (N,) in seconds."""
        t = np.asarray(t, dtype=float)
        s = np.einsum("ck,nck->nc", self.amplitudes, np.sin(2 * np.pi * self.frequencies * t[:, None, None] + self.phases))
        ws = self.workspace
        lo = np.concatenate([ws.position_min, ws.rotation_min])
        hi = np.concatenate([ws.position_max, ws.rotation_max])
        values = 0.5 * (lo + hi) + 0.5 * (hi - lo) * self.margin * s
        return values[:, :3], values[:, 3:]


@dataclass
class SimulationReport:
    path: str
    samples: int
    messages: int
    seconds: float
    noise: float
    format: str

    @property
    def rate(self) -> float:
        return self.samples / self.seconds if self.seconds > 0 else float("inf")


def simulate_log(
    geometry: Geometry,
    path,
    samples: int = 10_000,
    rate: float = 1000.0,
    noise: float = 0.0,
    format: str = "ros2",
    seed: int = 0,
    force: bool = False,
    progress: Callable[[int], None] | None = None,
) -> SimulationReport:
    """Write `samples` joint-state messages at `rate` Hz along a random smooth trajectory.

    /cdpr/joint_states: sensor_msgs/msg/JointState (CDR for `ros2`, JSON for `json`); name = the
    geometry's cable names, position = lengths by inverse kinematics plus N(0, noise^2) metres.
    /cdpr/true_pose: the pose each message was computed from (PoseStamped for `ros2`,
    foxglove.PoseInFrame for `json`), at the same log time and stamp. `progress(n)` is called
    with the number of samples written since its last call.
    """
    if format not in SIM_FORMATS:
        raise LogError(f"unknown log format {format!r}; choose one of {', '.join(SIM_FORMATS)}")
    if samples < 0:
        raise LogError(f"samples must be >= 0, got {samples}")
    if not (math.isfinite(rate) and rate > 0):
        raise LogError(f"rate must be a positive number of Hz, got {rate}")
    if not (math.isfinite(noise) and noise >= 0):
        raise LogError(f"noise must be a standard deviation >= 0 (metres), got {noise}")
    start = time.perf_counter()
    trajectory = Trajectory.random(geometry.workspace, seed)
    rng = np.random.default_rng([seed, 1])
    out = McapOutput(path, force, profile="ros2" if format == "ros2" else "")
    try:
        if format == "ros2":
            joints = out.channel_ros2(JOINT_STATES_TOPIC, schemas.JOINT_STATE)
            truth = out.channel_ros2(TRUE_POSE_TOPIC, schemas.POSE_STAMPED)
            joint_encoder = JointStateEncoder(geometry.cable_names)
            pose_encoder = PoseStampedEncoder(geometry.frame)
            encode_joints = joint_encoder.encode
            encode_pose = pose_encoder.encode
        else:
            joints = out.channel_json(JOINT_STATES_TOPIC, schemas.JOINT_STATE)
            truth = out.channel_json(TRUE_POSE_TOPIC, "foxglove.PoseInFrame")
            names = json.dumps(list(geometry.cable_names)).replace("%", "%%")
            m = geometry.num_cables
            joint_template = (
                '{"header":{"stamp":{"sec":%d,"nanosec":%d},"frame_id":""},"name":' + names
                + ',"position":[' + ",".join(["%r"] * m) + '],"velocity":[],"effort":[]}'
            )  # fmt: skip
            pose_template = (
                '{"timestamp":{"sec":%d,"nsec":%d},"frame_id":' + json.dumps(geometry.frame).replace("%", "%%")
                + ',"pose":{"position":{"x":%r,"y":%r,"z":%r},"orientation":{"x":%r,"y":%r,"z":%r,"w":%r}}}'
            )  # fmt: skip

            def encode_joints(sec, nsec, lengths):
                return (joint_template % (sec, nsec, *lengths)).encode()

            def encode_pose(sec, nsec, *pose):
                return (pose_template % (sec, nsec, *pose)).encode()

        period_ns = 1e9 / rate
        for first in range(0, samples, BATCH):
            index = np.arange(first, min(first + BATCH, samples))
            offsets = np.rint(index * period_ns).astype(np.int64)
            positions, angles = trajectory.at(offsets / 1e9)
            rotations = rotation_xyz(angles)
            lengths = geometry.inverse_kinematics(positions, rotations)
            if noise > 0:
                lengths = lengths + rng.normal(0.0, noise, lengths.shape)
            quaternions = quaternion_from_rotation(rotations)
            poses = np.concatenate([positions, quaternions], axis=1).tolist()
            log_times = (START_TIME_NS + offsets).tolist()
            payloads = []
            for log_time, row, pose in zip(log_times, lengths.tolist(), poses):
                sec, nsec = divmod(log_time, 10**9)
                payloads += (encode_joints(sec, nsec, row), encode_pose(sec, nsec, *pose))
            out.add_many(np.tile([joints, truth], len(index)), np.repeat(log_times, 2), payloads)
            if progress is not None:
                progress(len(index))
        out.close()
    except BaseException:
        out.abort()
        raise
    return SimulationReport(out.path, samples, out.messages, time.perf_counter() - start, noise, format)
