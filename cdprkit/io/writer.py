"""Solved poses into an MCAP log, for ROS 2 tools (`ros2`) or Foxglove (`foxglove`).

Topics (both formats):
  /cdpr/platform_pose  geometry_msgs/msg/PoseStamped (ros2, CDR) | foxglove.PoseInFrame (JSON)
  /tf                  tf2_msgs/msg/TFMessage        (ros2, CDR) | foxglove.FrameTransform (JSON)
  /cdpr/scene          foxglove.SceneUpdate (JSON), foxglove format only: cables, platform and
                       the position enclosure
  /cdpr/fk_status      cdprkit_msgs/msg/FkStatus (ros2: CDR; foxglove: JSON with the same fields),
                       one per input sample
The pose's frame is the geometry's `frame`; the transform goes from it to `child_frame`
("platform" unless told otherwise). The output appears under its name only when the writer
closes without an exception: one file, or (`bag=True`) a rosbag2 folder holding metadata.yaml
and the MCAP file.
"""

from __future__ import annotations

import contextlib
import os

import numpy as np
import orjson

from ..errors import LogError
from ..model.geometry import Geometry
from ..model.rotations import quaternion_from_rotation, rotation_from_quaternion
from ..util.atomic import AtomicFile, atomic_dir
from ..util.version import __version__
from . import schemas
from .bag import METADATA, bag_metadata, qos_metadata
from .cdr import FkStatusEncoder, PoseStampedEncoder, TFMessageEncoder
from .jsontext import SLOT, Slots, bool_texts, float_texts, int_texts, string_texts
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


class McapOutput:
    """An MCAP writer (`McapWriter`, zstd chunks) writing atomically, with channel registration.

    path: the output file, or with `bag=True` the rosbag2 folder (its MCAP file is NAME_0.mcap;
    ROS 2 messages only, since rosbag2 plays CDR)."""

    def __init__(self, path, force: bool, profile: str, bag: bool = False):
        self.path = os.fspath(path)
        self.bag = bag
        self._types: dict[int, tuple[str, str]] = {}  # channel -> (topic, type name)
        self.messages = 0
        if bag:
            self._folder = _BagFolder(self.path, force)
            self.out = None
            self.file = open(os.path.join(self._folder.temp, self._folder.mcap_name), "wb")
        else:
            self.out = AtomicFile(path, force, error=LogError)
            self.file = self.out.file
            self.path = self.out.path
        try:
            self.writer = McapWriter(self.file, profile=profile, library=LIBRARY)
        except BaseException:
            self.abort()
            raise

    def channel_ros2(self, topic: str, type_name: str) -> int:
        schema = self.writer.add_schema(type_name, "ros2msg", schemas.ROS2_MSGDEFS[type_name].encode())
        # rosbag2 keeps each topic's QoS in its channel's metadata (and `ros2 bag play` offers it)
        metadata = {"offered_qos_profiles": qos_metadata()} if self.bag else None
        return self._channel(topic, "cdr", schema, type_name, metadata)

    def channel_json(self, topic: str, type_name: str) -> int:
        if self.bag:
            raise LogError(f"{self.path}: a rosbag2 bag holds ROS 2 (CDR) messages; use the ros2 format")
        schema = self.writer.add_schema(type_name, "jsonschema", schemas.json_schema_bytes(type_name))
        return self._channel(topic, "json", schema, type_name, None)

    def _channel(self, topic: str, encoding: str, schema_id: int, type_name: str, metadata) -> int:
        channel = self.writer.add_channel(topic, encoding, schema_id, metadata)
        self._types[channel] = (topic, type_name)
        return channel

    def add_many(self, channels, log_times, payloads) -> None:
        """Messages in file order: channel ids (K,) (or one id), log times (K,), K payloads."""
        self.writer.add_messages(channels, log_times, payloads)
        self.messages += len(payloads)

    def close(self) -> None:
        try:
            self.writer.finish()
            if self.bag:
                self.file.close()
                counts = self.writer.channel_counts
                topics = [(topic, type_name, "", counts.get(c, 0)) for c, (topic, type_name) in self._types.items()]
                text = bag_metadata(self._folder.mcap_name, topics, *self.writer.time_range)
                with open(os.path.join(self._folder.temp, METADATA), "w", encoding="utf-8") as f:
                    f.write(text)
                self._folder.commit()
            else:
                self.out.commit()
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        if self.bag:
            self.file.close()
            self._folder.abort()
        else:
            self.out.abort()


class _BagFolder:
    """A rosbag2 folder built beside its name and moved into place whole (`util.atomic.atomic_dir`)."""

    def __init__(self, path: str, force: bool):
        if os.path.exists(path) and not force:
            raise LogError(f"{path}: already exists; use --force to replace it")
        if os.path.isfile(path):
            raise LogError(f"{path}: is a file, expected a bag folder name")
        if not os.path.isdir(os.path.dirname(os.path.abspath(path))):
            raise LogError(f"{path}: the folder {os.path.dirname(os.path.abspath(path))} does not exist")
        self.mcap_name = os.path.basename(os.path.normpath(path)) + "_0.mcap"
        self._stack = contextlib.ExitStack()
        self.temp = os.fspath(self._stack.enter_context(atomic_dir(path)))

    def commit(self) -> None:
        self._stack.close()

    def abort(self) -> None:
        self._stack.__exit__(LogError, LogError("aborted"), None)  # atomic_dir removes the folder


def _fk_status_columns(status: dict, n: int, num_cables: int) -> dict:
    """Every FkStatus field as an array of n rows; fields `status` lacks get their defaults."""
    unknown = set(status) - {name for name, _ in schemas.FK_STATUS_FIELDS}
    if unknown:
        raise ValueError(f"unknown FkStatus field(s) {', '.join(sorted(unknown))}")
    out = {}
    for name, kind in schemas.FK_STATUS_FIELDS:
        shape = {"f8[3]": (n, 3), "f8[]": (n, num_cables)}.get(kind, (n,))
        value = status.get(name, schemas.FK_STATUS_DEFAULTS[kind])
        if kind == "str":
            column = [value] * n if isinstance(value, str) else [str(v) for v in value]
            if len(column) != n:
                raise ValueError(f"FkStatus field {name!r} has {len(column)} values for {n} samples")
        else:
            dtype = {"i4": np.int32, "bool": bool}.get(kind, np.float64)
            column = np.broadcast_to(np.asarray(value, dtype=dtype), shape)
        out[name] = column
    return out


class _JsonFkStatus:
    """FkStatus as JSON, the fields in FkStatus.msg's order, from a `Slots` template."""

    def __init__(self, frame: str, num_cables: int):
        parts, self._slots = [], []  # self._slots: (field, kind, number of slots)
        for name, kind in schemas.FK_STATUS_FIELDS:
            count = {"f8[3]": 3, "f8[]": num_cables}.get(kind, 1)
            value = ",".join([SLOT] * count)
            parts.append(f'"{name}":' + (f"[{value}]" if kind in ("f8[3]", "f8[]") else value))
            self._slots.append((name, kind, count))
        head = '{"header":{"stamp":{"sec":' + SLOT + ',"nanosec":' + SLOT + '},"frame_id":' + orjson.dumps(frame).decode() + "},"
        self._template = Slots(head + ",".join(parts) + "}")

    def encode_many(self, secs, nanosecs, columns: dict) -> list[bytes]:
        n = len(secs)
        if not n:
            return []
        table = self._template.table(n)
        table[:, 1], table[:, 3] = int_texts(secs), int_texts(nanosecs)
        floats = [(name, count) for name, kind, count in self._slots if kind.startswith("f8")]
        matrix = np.concatenate([np.asarray(columns[name], dtype=np.float64).reshape(n, count) for name, count in floats], axis=1)
        texts = np.array(float_texts(matrix), dtype=object).reshape(n, -1)
        column, used = 5, 0  # slot j of the fields sits in table column 2 * (j + 2) + 1
        for name, kind, count in self._slots:
            if kind.startswith("f8"):
                table[:, column : column + 2 * count : 2] = texts[:, used : used + count]
                used += count
            elif kind == "i4":
                table[:, column] = int_texts(columns[name])
            elif kind == "bool":
                table[:, column] = bool_texts(columns[name])
            else:
                table[:, column] = string_texts(columns[name])
            column += 2 * count
        return Slots.join(table)


class PoseLogWriter:
    """Context manager writing poses and per-sample status; see the module docstring.

    >>> with PoseLogWriter("out.mcap", geometry, format="foxglove") as out:
    ...     out.write_samples(log_times, stamps, positions, quaternions, status={"status": statuses, ...})
    """

    def __init__(self, path, geometry: Geometry, format: str = "ros2", force: bool = False, child_frame: str = "platform",
                 bag: bool = False):  # fmt: skip
        if format not in FORMATS:
            raise LogError(f"unknown output format {format!r}; choose one of {', '.join(FORMATS)}")
        if child_frame == geometry.frame:
            raise LogError(f"the platform frame {child_frame!r} must differ from the geometry's frame")
        if bag and format != "ros2":
            raise LogError(f"{os.fspath(path)}: a rosbag2 bag holds ROS 2 (CDR) messages; use the ros2 format")
        self.geometry, self.format, self.child_frame = geometry, format, child_frame
        self.poses = self.statuses = 0
        self._out = McapOutput(path, force, profile="ros2" if format == "ros2" else "", bag=bag)
        self.path = self._out.path
        out = self._out
        m = geometry.num_cables
        try:
            if format == "ros2":
                self._pose = out.channel_ros2(POSE_TOPIC, schemas.POSE_STAMPED)
                self._tf = out.channel_ros2(TF_TOPIC, schemas.TF_MESSAGE)
                self._status = out.channel_ros2(STATUS_TOPIC, schemas.FK_STATUS)
                self._pose_encoder = PoseStampedEncoder(geometry.frame)
                self._tf_encoder = TFMessageEncoder(geometry.frame, child_frame)
                self._status_encoder = FkStatusEncoder(schemas.FK_STATUS_FIELDS, geometry.frame, m)
            else:
                self._pose = out.channel_json(POSE_TOPIC, "foxglove.PoseInFrame")
                self._tf = out.channel_json(TF_TOPIC, "foxglove.FrameTransform")
                self._scene = out.channel_json(SCENE_TOPIC, "foxglove.SceneUpdate")
                self._status = out.channel_json(STATUS_TOPIC, schemas.FK_STATUS)
                self._scene_renderer = SceneRenderer(geometry, child_frame)
                self._status_encoder = _JsonFkStatus(geometry.frame, m)
                frame, child = orjson.dumps(geometry.frame).decode(), orjson.dumps(child_frame).decode()
                # Slots: sec, nsec, then x y z qx qy qz qw.
                stamp = '{"sec":' + SLOT + ',"nsec":' + SLOT + "}"
                xyz = '{"x":' + SLOT + ',"y":' + SLOT + ',"z":' + SLOT + "}"
                xyzw = '{"x":' + SLOT + ',"y":' + SLOT + ',"z":' + SLOT + ',"w":' + SLOT + "}"
                self._pose_template = Slots('{"timestamp":' + stamp + ',"frame_id":' + frame + ',"pose":{"position":' + xyz
                                            + ',"orientation":' + xyzw + "}}")  # fmt: skip
                self._tf_template = Slots('{"timestamp":' + stamp + ',"parent_frame_id":' + frame + ',"child_frame_id":' + child
                                          + ',"translation":' + xyz + ',"rotation":' + xyzw + "}")  # fmt: skip
        except BaseException:
            out.abort()
            raise

    # --- writing -------------------------------------------------------------------------------
    def write_samples(self, log_times, stamps, positions, quaternions=None, rotations=None, status=None) -> None:
        """Samples, as arrays: for each, its pose messages (pose, transform, and in foxglove the
        scene) when it has a pose, then its status; the one way poses are written.

        log_times (N,) ns; stamps (N, 2) (sec, nanosec); positions (N, 3), a row with NaN meaning
        no pose for that sample (its status is still written); quaternions (N, 4) (x, y, z, w)
        and/or rotations (N, 3, 3): either one is enough (rotations are only needed for the
        foxglove scene; missing quaternions come from `quaternion_from_rotation`, missing
        rotations from `rotation_from_quaternion`). Only rows with a pose are read. status: None
        (no status messages) or {FkStatus field: N values} (schemas.FK_STATUS_FIELDS; a field
        left out gets its default: NaN, -1, False or ''). Its position_min / position_max, where
        finite, are drawn in the foxglove scene as a translucent box.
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
        columns = _fk_status_columns(status, n, self.geometry.num_cables) if status is not None else None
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
            boxes = None
            if columns is not None:
                boxes = np.stack([columns["position_min"][rows], columns["position_max"][rows]], axis=2)  # (P, 3, 2)
            scenes = self._scene_renderer.render_many(secs, nanosecs, positions[rows], R, boxes) if p else []
            per_pose = [(self._pose, poses), (self._tf, tfs), (self._scene, scenes)]
        statuses = []
        if columns is not None:
            statuses = self._status_encoder.encode_many(stamps[:, 0], stamps[:, 1], columns)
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

