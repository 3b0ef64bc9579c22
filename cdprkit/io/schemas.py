"""Message definitions written into logs: ROS 2 msgdefs (ros2msg) and JSON schemas (jsonschema).

ROS 2 definitions follow rosbag2's convention: the top-level type's fields, then each dependency
after a line of 80 '=' and a `MSG: pkg/Type` line. The JSON schemas of `foxglove.*` types follow
Foxglove's published schemas (github.com/foxglove/foxglove-sdk, schemas/jsonschema), restricted
to the fields cdprkit writes; extra properties are allowed by JSON Schema, so readers that know
the full schema decode these messages unchanged.
"""

from __future__ import annotations

import json
import re
from importlib.resources import files

SEPARATOR = "=" * 80 + "\n"


def _msgdef(fields: str, *dependencies: tuple[str, str]) -> str:
    text = fields.strip() + "\n"
    for name, body in dependencies:
        text += SEPARATOR + f"MSG: {name}\n" + body.strip() + "\n"
    return text


_TIME = ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec")
_HEADER = ("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id")
_POINT = ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z")
_QUATERNION = ("geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1")
_VECTOR3 = ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z")
_POSE = ("geometry_msgs/Pose", "Point position\nQuaternion orientation")
_TRANSFORM = ("geometry_msgs/Transform", "Vector3 translation\nQuaternion rotation")
_TRANSFORM_STAMPED = (
    "geometry_msgs/TransformStamped",
    "std_msgs/Header header\nstring child_frame_id\nTransform transform",
)

FK_STATUS = "cdprkit_msgs/msg/FkStatus"
# The definition, as ros2/cdprkit_msgs/msg/FkStatus.msg ships it for ROS 2 workspaces (a test keeps
# the two the same).
FK_STATUS_MSG = files(__package__).joinpath("FkStatus.msg").read_text(encoding="utf-8")


def msg_fields(text: str) -> list[tuple[str, str]]:
    """(type, name) of each field of a .msg text, comments and blank lines left out."""
    fields = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            type_name, name = line.split()[:2]
            fields.append((type_name, name))
    return fields


# Per-sample fields after the header, for the encoders: (name, kind, the default of a sample
# that lacks it). Kinds: f8 (NaN default), f8[3], f8[] (one per cable), i4, bool, str.
_KINDS = {"float64": "f8", "float64[3]": "f8[3]", "float64[]": "f8[]", "int32": "i4", "bool": "bool", "string": "str"}
FK_STATUS_FIELDS = tuple((name, _KINDS[t]) for t, name in msg_fields(FK_STATUS_MSG)[1:])
FK_STATUS_DEFAULTS = {"f8": float("nan"), "f8[3]": float("nan"), "f8[]": float("nan"), "i4": -1, "bool": False, "str": ""}

JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"

ROS2_MSGDEFS = {
    JOINT_STATE: _msgdef(
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort",
        _HEADER,
        _TIME,
    ),
    POSE_STAMPED: _msgdef("std_msgs/Header header\nPose pose", _HEADER, _TIME, _POSE, _POINT, _QUATERNION),
    FK_STATUS: _msgdef(re.sub(r"(?m)^#.*\n|[ \t]*#.*$", "", FK_STATUS_MSG).strip(), _HEADER, _TIME),
    TF_MESSAGE: _msgdef(
        "geometry_msgs/TransformStamped[] transforms",
        _TRANSFORM_STAMPED,
        _HEADER,
        _TIME,
        _TRANSFORM,
        _VECTOR3,
        _QUATERNION,
    ),
}

# --- JSON schemas --------------------------------------------------------------------------------

_NUMBER = {"type": "number"}
_FOX_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}
_ROS_TIME = {
    "type": "object",
    "properties": {
        "sec": {"type": "integer"},
        "nanosec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
}


def _xyz(title: str) -> dict:
    return {"title": title, "type": "object", "properties": {k: _NUMBER for k in "xyz"}, "required": list("xyz")}


_VEC3 = _xyz("foxglove.Vector3")
_POINT3 = _xyz("foxglove.Point3")
_QUAT = {"title": "foxglove.Quaternion", "type": "object", "properties": {k: _NUMBER for k in "xyzw"}, "required": list("xyzw")}
_FOX_POSE = {
    "title": "foxglove.Pose",
    "type": "object",
    "properties": {"position": _VEC3, "orientation": _QUAT},
    "required": ["position", "orientation"],
}
_COLOR = {"title": "foxglove.Color", "type": "object", "properties": {k: _NUMBER for k in "rgba"}, "required": list("rgba")}
_INDICES = {"type": "array", "items": {"type": "integer", "minimum": 0}}

POSE_IN_FRAME_SCHEMA = {
    "title": "foxglove.PoseInFrame",
    "description": "A timestamped pose for an object or reference frame in 3D space",
    "type": "object",
    "properties": {"timestamp": _FOX_TIME, "frame_id": {"type": "string"}, "pose": _FOX_POSE},
    "required": ["timestamp", "frame_id", "pose"],
}

FRAME_TRANSFORM_SCHEMA = {
    "title": "foxglove.FrameTransform",
    "description": "A transform between two reference frames in 3D space",
    "type": "object",
    "properties": {
        "timestamp": _FOX_TIME,
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": _VEC3,
        "rotation": _QUAT,
    },
    "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"],
}

_LINE = {
    "title": "foxglove.LinePrimitive",
    "type": "object",
    "properties": {
        "type": {
            "title": "foxglove.LineType",
            "oneOf": [
                {"title": "LINE_STRIP", "const": 0},
                {"title": "LINE_LOOP", "const": 1},
                {"title": "LINE_LIST", "const": 2},
            ],
        },
        "pose": _FOX_POSE,
        "thickness": _NUMBER,
        "scale_invariant": {"type": "boolean"},
        "points": {"type": "array", "items": _POINT3},
        "color": _COLOR,
        "colors": {"type": "array", "items": _COLOR},
        "indices": _INDICES,
    },
    "required": ["type", "pose", "thickness", "scale_invariant", "points", "color", "colors", "indices"],
}
_TRIANGLES = {
    "title": "foxglove.TriangleListPrimitive",
    "type": "object",
    "properties": {
        "pose": _FOX_POSE,
        "points": {"type": "array", "items": _POINT3},
        "color": _COLOR,
        "colors": {"type": "array", "items": _COLOR},
        "indices": _INDICES,
    },
    "required": ["pose", "points", "color", "colors", "indices"],
}
_DURATION = {
    "type": "object",
    "title": "duration",
    "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
}
_ENTITY = {
    "title": "foxglove.SceneEntity",
    "type": "object",
    "properties": {
        "timestamp": _FOX_TIME,
        "frame_id": {"type": "string"},
        "id": {"type": "string"},
        "lifetime": _DURATION,
        "frame_locked": {"type": "boolean"},
        "metadata": {
            "type": "array",
            "items": {
                "title": "foxglove.KeyValuePair",
                "type": "object",
                "properties": {"key": {"type": "string"}, "value": {"type": "string"}},
            },
        },
        "lines": {"type": "array", "items": _LINE},
        "triangles": {"type": "array", "items": _TRIANGLES},
    },
}
SCENE_UPDATE_SCHEMA = {
    "title": "foxglove.SceneUpdate",
    "description": "An update to the entities displayed in a 3D scene",
    "type": "object",
    "properties": {
        "deletions": {
            "type": "array",
            "items": {
                "title": "foxglove.SceneEntityDeletion",
                "type": "object",
                "properties": {
                    "timestamp": _FOX_TIME,
                    "type": {"oneOf": [{"title": "MATCHING_ID", "const": 0}, {"title": "ALL", "const": 1}]},
                    "id": {"type": "string"},
                },
            },
        },
        "entities": {"type": "array", "items": _ENTITY},
    },
}

JOINT_STATE_SCHEMA = {
    "title": JOINT_STATE,
    "description": "ROS 2 sensor_msgs/msg/JointState as JSON: cable lengths in `position`, matched by `name`",
    "type": "object",
    "properties": {
        "header": {"type": "object", "properties": {"stamp": _ROS_TIME, "frame_id": {"type": "string"}}},
        "name": {"type": "array", "items": {"type": "string"}},
        "position": {"type": "array", "items": _NUMBER},
        "velocity": {"type": "array", "items": _NUMBER},
        "effort": {"type": "array", "items": _NUMBER},
    },
    "required": ["header", "name", "position"],
}

_NUMBER_OR_NULL = {"type": ["number", "null"]}  # JSON has no NaN: a number a method does not give is null
_JSON_KINDS = {
    "f8": _NUMBER_OR_NULL,
    "f8[3]": {"type": "array", "items": _NUMBER_OR_NULL, "minItems": 3, "maxItems": 3},
    "f8[]": {"type": "array", "items": _NUMBER_OR_NULL},
    "i4": {"type": "integer"},
    "bool": {"type": "boolean"},
    "str": {"type": "string"},
}


def _comments(text: str) -> dict[str, str]:
    out = {}
    for line in text.splitlines():
        code, _, comment = line.partition("#")
        if code.strip() and comment.strip():
            out[code.split()[1]] = comment.strip()
    return out


_DESCRIPTIONS = _comments(FK_STATUS_MSG)
FK_STATUS_SCHEMA = {
    "title": FK_STATUS,
    "description": "Outcome of one forward-kinematics solve by cdprkit (one per input sample); the fields of FkStatus.msg",
    "type": "object",
    "properties": {
        "header": {"type": "object", "properties": {"stamp": _ROS_TIME, "frame_id": {"type": "string"}},
                   "required": ["stamp", "frame_id"]},  # fmt: skip
        **{name: {**_JSON_KINDS[kind], "description": _DESCRIPTIONS.get(name, "")} for name, kind in FK_STATUS_FIELDS},
    },
    "required": ["header", *(name for name, _ in FK_STATUS_FIELDS)],
}

JSON_SCHEMAS = {
    "foxglove.PoseInFrame": POSE_IN_FRAME_SCHEMA,
    "foxglove.FrameTransform": FRAME_TRANSFORM_SCHEMA,
    "foxglove.SceneUpdate": SCENE_UPDATE_SCHEMA,
    JOINT_STATE: JOINT_STATE_SCHEMA,
    FK_STATUS: FK_STATUS_SCHEMA,
}


def json_schema_bytes(name: str) -> bytes:
    return json.dumps(JSON_SCHEMAS[name], separators=(",", ":")).encode()
