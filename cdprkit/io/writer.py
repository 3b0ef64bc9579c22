"""Solved poses into an MCAP log, for ROS 2 tools (`ros2`) or Foxglove (`foxglove`).

Topics (both formats):
  /cdpr/platform_pose  geometry_msgs/msg/PoseStamped (ros2, CDR) | foxglove.PoseInFrame (JSON)
  /tf                  tf2_msgs/msg/TFMessage        (ros2, CDR) | foxglove.FrameTransform (JSON)
  /cdpr/scene          foxglove.SceneUpdate (JSON), foxglove format only: cables and platform
  /cdpr/fk_status      cdprkit.FkStatus (JSON), one per input sample, in both formats
The pose's frame is the geometry's `frame`; the transform goes from it to `child_frame`
("platform" unless told otherwise). The file appears under its name only when the writer closes
without an exception (see `AtomicFile`).
"""

from __future__ import annotations

import json
import math

import numpy as np

from ..util.version import __version__
from ..errors import LogError
from ..model.geometry import Geometry
from ..model.rotations import quaternion_from_rotation, rotation_from_quaternion
from . import schemas
from ..util.atomic import AtomicFile
from .cdr import PoseStampedEncoder, TFMessageEncoder
from .jsonrows import SLOT, Slots, float_texts, int_texts, json_safe, json_rows
from .mcap_writer import McapWriter
from .scene import SceneRenderer

FORMATS = ("ros2", "foxglove")
POSE_TOPIC = "/cdpr/platform_pose"
TF_TOPIC = "/tf"
SCENE_TOPIC = "/cdpr/scene"
STATUS_TOPIC = "/cdpr/fk_status"
TRUE_POSE_TOPIC = "/cdpr/true_pose"
JOINT_STATES_TOPIC = "/cdpr/joint_states"
LIBRARY = f"cdprkit/{__version__}"


def quaternion_of(rotation) -> tuple[float, float, float, float]:
    """(x, y, z, w) of one rotation matrix: `quaternion_from_rotation` without numpy's per-call cost."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = np.asarray(rotation, dtype=float).tolist()
    trace = m00 + m11 + m22
    if trace >= max(m00, m11, m22):
        q = (m21 - m12, m02 - m20, m10 - m01, 1.0 + trace)
    elif m00 >= m11 and m00 >= m22:
        q = (1.0 + m00 - m11 - m22, m01 + m10, m02 + m20, m21 - m12)
    elif m11 >= m22:
        q = (m01 + m10, 1.0 - m00 + m11 - m22, m12 + m21, m02 - m20)
    else:
        q = (m02 + m20, m12 + m21, 1.0 - m00 - m11 + m22, m10 - m01)
    s = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if q[3] < 0:
        s = -s
    return (q[0] / s, q[1] / s, q[2] / s, q[3] / s)


def _json(value) -> bytes:
    try:
        return json.dumps(value, separators=(",", ":"), allow_nan=False).encode()
    except ValueError:  # NaN/inf somewhere: JSON has no such numbers, write null
        return json.dumps(json_safe(value), separators=(",", ":"), allow_nan=False).encode()


class McapOutput:
    """An MCAP writer (`McapWriter`, zstd chunks) on an `AtomicFile`, with channel
    registration by (topic, type)."""

    def __init__(self, path, force: bool, profile: str):
        self.out = AtomicFile(path, force, error=LogError)
        try:
            self.writer = McapWriter(self.out.file, profile=profile, library=LIBRARY)
        except BaseException:
            self.out.abort()
            raise
        self.channels: dict[str, int] = {}
        self.path = self.out.path
        self.messages = 0

    def channel_ros2(self, topic: str, type_name: str) -> int:
        schema = self.writer.add_schema(type_name, "ros2msg", schemas.ROS2_MSGDEFS[type_name].encode())
        return self._channel(topic, "cdr", schema)

    def channel_json(self, topic: str, type_name: str) -> int:
        schema = self.writer.add_schema(type_name, "jsonschema", schemas.json_schema_bytes(type_name))
        return self._channel(topic, "json", schema)

    def _channel(self, topic: str, encoding: str, schema_id: int) -> int:
        channel = self.writer.add_channel(topic, encoding, schema_id)
        self.channels[topic] = channel
        return channel

    def add(self, channel: int, log_time: int, data: bytes) -> None:
        self.writer.add_message(channel, log_time, data)
        self.messages += 1

    def add_many(self, channels, log_times, payloads) -> None:
        """Messages in file order: channel ids (K,), log times (K,), K payloads."""
        self.writer.add_messages(channels, log_times, payloads)
        self.messages += len(payloads)

    def close(self) -> None:
        try:
            self.writer.finish()
        except BaseException:
            self.out.abort()
            raise
        self.out.commit()

    def abort(self) -> None:
        self.out.abort()


class PoseLogWriter:
    """Context manager writing poses and per-sample status; see the module docstring.

    >>> with PoseLogWriter("out.mcap", geometry, format="foxglove") as out:
    ...     out.write_pose(log_time, (sec, nanosec), position, rotation)
    ...     out.write_status(log_time, {"status": "certified", ...})
    """

    def __init__(self, path, geometry: Geometry, format: str = "ros2", force: bool = False, child_frame: str = "platform"):
        if format not in FORMATS:
            raise LogError(f"unknown output format {format!r}; choose one of {', '.join(FORMATS)}")
        if child_frame == geometry.frame:
            raise LogError(f"the platform frame {child_frame!r} must differ from the geometry's frame")
        self.geometry, self.format, self.child_frame = geometry, format, child_frame
        self.poses = self.statuses = 0
        self._out = McapOutput(path, force, profile="ros2" if format == "ros2" else "")
        self.path = self._out.path
        out = self._out
        try:
            if format == "ros2":
                self._pose = out.channel_ros2(POSE_TOPIC, schemas.POSE_STAMPED)
                self._tf = out.channel_ros2(TF_TOPIC, schemas.TF_MESSAGE)
                self._pose_encoder = PoseStampedEncoder(geometry.frame)
                self._tf_encoder = TFMessageEncoder(geometry.frame, child_frame)
            else:
                self._pose = out.channel_json(POSE_TOPIC, "foxglove.PoseInFrame")
                self._tf = out.channel_json(TF_TOPIC, "foxglove.FrameTransform")
                self._scene = out.channel_json(SCENE_TOPIC, "foxglove.SceneUpdate")
                self._scene_renderer = SceneRenderer(geometry, child_frame)
                frame, child = json.dumps(geometry.frame), json.dumps(child_frame)
                # Slots: sec, nsec, then x y z qx qy qz qw as repr() texts (what json.dumps writes).
                stamp = '{"sec":' + SLOT + ',"nsec":' + SLOT + "}"
                xyz = '{"x":' + SLOT + ',"y":' + SLOT + ',"z":' + SLOT + "}"
                xyzw = '{"x":' + SLOT + ',"y":' + SLOT + ',"z":' + SLOT + ',"w":' + SLOT + "}"
                self._pose_template = Slots('{"timestamp":' + stamp + ',"frame_id":' + frame + ',"pose":{"position":' + xyz
                                            + ',"orientation":' + xyzw + "}}")  # fmt: skip
                self._tf_template = Slots('{"timestamp":' + stamp + ',"parent_frame_id":' + frame + ',"child_frame_id":' + child
                                          + ',"translation":' + xyz + ',"rotation":' + xyzw + "}")  # fmt: skip
            self._status = out.channel_json(STATUS_TOPIC, schemas.FK_STATUS)
        except BaseException:
            out.abort()
            raise

    # --- writing -------------------------------------------------------------------------------
    def write_pose(self, log_time: int, stamp, position, rotation=None, quaternion=None) -> None:
        """One pose: position (3,) metres, and rotation (3, 3) or quaternion (x, y, z, w)."""
        x, y, z = (float(v) for v in position)
        q = quaternion_of(rotation) if quaternion is None else tuple(float(v) for v in quaternion)
        values = (x, y, z, *q)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"pose at log time {log_time} is not finite: {values}")
        sec, nanosec = int(stamp[0]), int(stamp[1])
        out = self._out
        if self.format == "ros2":
            out.add(self._pose, log_time, self._pose_encoder.encode(sec, nanosec, *values))
            out.add(self._tf, log_time, self._tf_encoder.encode(sec, nanosec, *values))
        else:
            texts = (str(sec), str(nanosec), *map(float.__repr__, values))
            out.add(self._pose, log_time, self._pose_template.fill(texts))
            out.add(self._tf, log_time, self._tf_template.fill(texts))
            R = rotation if rotation is not None else _rotation(q)
            out.add(self._scene, log_time, self._scene_renderer.render(sec, nanosec, (x, y, z), R))
        self.poses += 1

    def write_poses(self, log_times, stamps, positions, rotations) -> None:
        """A batch: log_times (N,), stamps (N, 2), positions (N, 3), rotations (N, 3, 3)."""
        quaternions = quaternion_from_rotation(rotations)
        rotations = np.asarray(rotations)
        for i, t in enumerate(np.asarray(log_times).tolist()):
            self.write_pose(t, stamps[i], positions[i], rotations[i] if self.format == "foxglove" else None, quaternions[i])

    def write_status(self, log_time: int, status: dict) -> None:
        """The outcome of one sample on /cdpr/fk_status (a JSON object; NaN/inf become null)."""
        self._out.add(self._status, log_time, _json(status))
        self.statuses += 1

    def write_samples(self, log_times, stamps, positions, quaternions=None, rotations=None, status=None) -> None:
        """A chunk of samples at once: the messages that `write_pose` and `write_status` write for
        each sample, in the same order (pose, transform, scene, status), from arrays.

        log_times (N,) ns; stamps (N, 2) (sec, nanosec); positions (N, 3), a row with NaN meaning
        no pose for that sample (its status is still written); quaternions (N, 4) (x, y, z, w)
        and/or rotations (N, 3, 3): either one is enough (rotations are only needed for the
        foxglove scene; missing quaternions come from `quaternion_from_rotation`, missing
        rotations from `rotation_from_quaternion`). Only rows with a pose are read. status: None (no
        status messages) or columns {key: N values} (see `jsonrows`): each status is
        {"stamp": {"sec", "nanosec"}, then the columns in order}; NaN/inf and None are written
        null, a masked entry (numpy.ma) leaves its key out of that sample's status.
        """
        log_times = np.asarray(log_times, dtype=np.int64)
        n = len(log_times)
        stamps = np.asarray(stamps, dtype=np.int64).reshape(n, 2)
        positions = np.asarray(positions, dtype=np.float64).reshape(n, 3)
        if n and not (stamps[:, 0].min() >= -(2**31) and stamps[:, 0].max() < 2**31 and stamps[:, 1].min() >= 0
                      and stamps[:, 1].max() < 2**32):  # fmt: skip
            raise ValueError("stamp out of range: sec must fit int32, nanosec uint32 (builtin_interfaces/Time)")
        has_pose = np.isfinite(positions).all(axis=1)
        rows = np.flatnonzero(has_pose)
        p = len(rows)
        if quaternions is None:
            if rotations is None:
                raise ValueError("write_samples needs quaternions or rotations")
            q = quaternion_from_rotation(np.asarray(rotations, dtype=np.float64)[rows]) if p else np.empty((0, 4))
        else:
            q = np.asarray(quaternions, dtype=np.float64).reshape(n, 4)[rows]
        bad = ~np.isfinite(q).all(axis=1)
        if bad.any():
            i = rows[np.argmax(bad)]
            raise ValueError(f"pose at log time {log_times[i]} is not finite: quaternion {q[np.argmax(bad)].tolist()}")
        secs, nanosecs = stamps[rows, 0], stamps[rows, 1]
        values = np.concatenate([positions[rows], q], axis=1)  # (P, 7): x y z qx qy qz qw
        if self.format == "ros2":
            per_pose = [(self._pose, self._pose_encoder.encode_many(secs, nanosecs, values)),
                        (self._tf, self._tf_encoder.encode_many(secs, nanosecs, values))]  # fmt: skip
        else:
            # Slots sec, nsec, x y z qx qy qz qw: texts made once for both messages, a table per template.
            slots = np.empty((p, 9), dtype=object)
            slots[:, 0], slots[:, 1] = int_texts(secs), int_texts(nanosecs)
            slots[:, 2:] = np.array(float_texts(values), dtype=object).reshape(p, 7)
            tables = [self._pose_template.table(p), self._tf_template.table(p)]
            for table in tables:
                table[:, 1::2] = slots
            poses, tfs = map(Slots.join, tables)
            R = rotation_from_quaternion(q) if rotations is None else np.asarray(rotations, dtype=np.float64)[rows]
            scenes = self._scene_renderer.render_many(secs, nanosecs, positions[rows], R) if p else []
            per_pose = [(self._pose, poses), (self._tf, tfs), (self._scene, scenes)]
        statuses = []
        if status is not None:
            lead = ['"stamp":{"sec":%d,"nanosec":%d}' % s for s in map(tuple, stamps.tolist())]
            statuses = [text.encode() for text in json_rows(status, n, lead)]
        # File order: each sample's pose messages, then its status.
        k = len(per_pose)
        counts = has_pose * k + (status is not None)
        first = np.cumsum(counts) - counts  # index of each sample's first message
        total = int(counts.sum())
        channels = np.empty(total, dtype=np.uint16)
        payloads = np.empty(total, dtype=object)
        for j, (channel, messages) in enumerate(per_pose):
            at = first[rows] + j
            channels[at] = channel
            payloads[at] = messages
        if status is not None:
            at = first + counts - 1
            channels[at] = self._status
            payloads[at] = statuses
        self._out.add_many(channels, np.repeat(log_times, counts), payloads.tolist())
        self.poses += p
        self.statuses += len(statuses)

    # --- closing -------------------------------------------------------------------------------
    def close(self) -> None:
        """Finish the file and move it to its name."""
        self._out.close()

    def abort(self) -> None:
        """Drop everything written; nothing appears under the output name."""
        self._out.abort()

    def __enter__(self) -> "PoseLogWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def _rotation(q) -> np.ndarray:
    return rotation_from_quaternion(np.asarray(q))
