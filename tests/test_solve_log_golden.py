"""A whole `solve_log` foxglove run (JSON input, reader + pipeline + writer), every message decoded
by mcap's reader and json, and compared with what the input and the stub imply, computed here
independently: statuses and messages per sample (bad ones included), times and stamps, the poses
(quaternions and cable attachment points against mpmath), the numbers' text form (compact JSON,
shortest round-trip digits).

The solver is a stub (a fixed function of the lengths), so what is checked depends on cdprkit's
log code alone, not on the trained network or the interval solver, and not on libm's last bits
(floats computed through sin/cos are compared to 1e-12).
"""

import json
from pathlib import Path

import mpmath
import numpy as np
import orjson
from mcap.reader import make_reader
from mcap.writer import Writer

from cdprkit import Geometry
from cdprkit.apps import solve_log
from cdprkit.fk.results import Results
from cdprkit.io.schemas import JOINT_STATE
from cdprkit.model.rotations import rotation_xyz

N = 2500
T0 = 1_704_067_200


class StubBundle:
    """What solve_log needs of a bundle; solve_many is deterministic in the lengths."""

    def __init__(self, geometry):
        self.geometry = geometry

    def solve_many(self, lengths, method, tolerance=None, threads=1, **_):
        n = len(lengths)
        none = lengths[:, 6] > 9.6  # some samples without a pose
        position = (lengths[:, :3] - 7.0) * 0.37
        rotation = rotation_xyz((lengths[:, 3:6] - 7.0) * 0.21)
        position[none], rotation[none] = np.nan, np.nan
        residual = lengths[:, 0] * 1.3e-9  # small: repr writes them in exponent form
        residual[none] = np.nan
        half = lengths[:, 1:2] * 1.55e-11  # a small enclosure: its numbers are written in exponent form
        box = np.stack([position - half, position + half], axis=2)
        return Results(
            method="certified", status=np.where(none, "none", "unique").astype(object), position=position,
            rotation=rotation, time_s=lengths[:, 7] * 1.7e-5, max_residual=residual, reason=np.full(n, "", dtype=object),
            position_box=box, boxes=1 + (lengths[:, 2] * 10).astype(np.int64) % 4,
        )  # fmt: skip


def input_records(geometry):
    """N JSON joint states (json.dumps' default separators), with a bad message every so often:
    (log time, data, lengths or None, what the sample should get)."""
    rng = np.random.default_rng(11)
    names = list(geometry.cable_names)
    out = []
    for i in range(N):
        position = rng.uniform(5.0, 10.0, len(names)).tolist()
        n = list(names)
        expect = None
        if i % 97 == 5:
            position[2] = None  # NaN
            expect = f"invalid cable length(s): {names[2]} = nan"
        elif i % 89 == 7:
            position[4] = -1.0
            expect = f"invalid cable length(s): {names[4]} = -1 < 0"
        elif i % 101 == 9:
            n, position = n[:2] + n[3:], position[:2] + position[3:]
            expect = f"missing cable(s) {names[2]}"
        elif i % 13 == 0:
            position[i % 8] = round(position[i % 8], 2)  # a short number
        stamp = {"sec": T0 + i // 1000, "nanosec": (i % 1000) * 1_000_000}
        data = json.dumps({"header": {"stamp": stamp, "frame_id": ""}, "name": n, "position": position}).encode()
        if i % 211 == 17:
            data = b'{"name": [broken'
            expect = "cannot decode message"
        out.append((T0 * 10**9 + i * 1_000_000, data, None if expect else position, expect))
    return out


def write_input(path, records):
    with open(path, "wb") as f:
        writer = Writer(f, chunk_size=200_000)
        writer.start()
        channel = writer.register_channel("/cdpr/joint_states", "json", writer.register_schema(JOINT_STATE, "jsonschema", b"{}"))
        for t, data, _, _ in records:
            writer.add_message(channel, t, data, t)
        writer.finish()


def mp_quaternion(angles):
    """(x, y, z, w) of R = Rx(a) Ry(b) Rz(c) in mpmath: the product qx qy qz."""
    def mul(p, q):
        (x1, y1, z1, w1), (x2, y2, z2, w2) = p, q
        return (w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2)
    halves = [mpmath.mpf(float(v)) / 2 for v in angles]
    axes = [(mpmath.sin(h) if k == 0 else 0, mpmath.sin(h) if k == 1 else 0, mpmath.sin(h) if k == 2 else 0, mpmath.cos(h))
            for k, h in enumerate(halves)]
    return mul(mul(axes[0], axes[1]), axes[2])


def mp_rotate(q, v):
    x, y, z, w = q
    R = mpmath.matrix([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                       [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                       [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return R * mpmath.matrix([mpmath.mpf(float(c)) for c in v])


def close(a, b, tol=1e-12):
    return abs(float(a) - float(b)) <= tol


def by_topic(path):
    out = {}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append((message.log_time, message.publish_time, message.data))
    return out


def test_solve_log_foxglove_output_matches_an_independent_computation(tmp_path):
    geometry = Geometry.from_yaml(Path(__file__).resolve().parent.parent / "geometries" / "ipanema3.yaml")
    records = input_records(geometry)
    log, out = tmp_path / "in.mcap", tmp_path / "out.mcap"
    write_input(log, records)
    summary = solve_log(StubBundle(geometry), log, out, chunk=700, tracking=False)
    topics = by_topic(out)
    assert set(topics) == {"/cdpr/fk_status", "/cdpr/platform_pose", "/tf", "/cdpr/scene"}
    status = topics["/cdpr/fk_status"]
    assert [t for t, _, _ in status] == [t for t, _, _, _ in records]
    mpmath.mp.dps = 30
    posed = []
    nulls = [None] * 3
    for (t, publish, data), (t_in, _, lengths, expect) in zip(status, records):
        message = json.loads(data)
        assert publish == t
        # compact JSON with the shortest round-trip digits, as orjson writes it
        assert data == orjson.dumps(message)
        i = (t - T0 * 10**9) // 1_000_000
        stamp = {"sec": T0 + i // 1000, "nanosec": (i % 1000) * 1_000_000}
        assert message["method"] == "certified" and message["iterations"] == -1
        assert message["rotation_max_angle_deg"] is None
        assert message["injective"] is False
        if expect is not None:
            assert message["status"] == "invalid_input" and message["message"].startswith(expect), (i, message)
            bad_stamp = {"sec": 0, "nanosec": 0} if expect == "cannot decode message" else stamp
            assert message["header"] == {"stamp": bad_stamp, "frame_id": "world"}
            assert message["boxes"] == -1 and message["solve_time_us"] is None and message["tolerance"] is None
            assert not message["certified"] and not message["has_pose"] and message["start"] == ""
            assert message["position_min"] == message["position_max"] == nulls
            continue
        assert message["header"] == {"stamp": stamp, "frame_id": "world"} and message["start"] == "network"
        assert message["boxes"] == 1 + int(lengths[2] * 10) % 4 and message["tolerance"] == 0.0
        assert close(message["solve_time_us"], lengths[7] * 17.0, 1e-9)
        if lengths[6] > 9.6:
            assert message["status"] == "none" and message["message"] == "no pose (none)", (i, message)
            assert message["max_cable_residual"] is None and message["enclosure_width"] is None
            assert message["position_min"] == message["position_max"] == nulls
            assert not message["certified"] and not message["has_pose"]
            assert message["cable_residuals"] == [None] * geometry.num_cables and message["worst_cable"] == ""
            continue
        assert message["status"] == "unique" and message["message"] == "" and message["certified"] and message["has_pose"]
        assert message["max_cable_residual"] == lengths[0] * 1.3e-9
        # the enclosure the stub reports, position +- lengths[1] * 1.55e-11, written exactly
        centre = (np.array(lengths[:3]) - 7.0) * 0.37
        half = lengths[1] * 1.55e-11
        assert message["position_min"] == list(centre - half) and message["position_max"] == list(centre + half)
        assert message["enclosure_width"] == float(np.max((centre + half) - (centre - half)))
        posed.append((t, stamp, lengths, message))
    assert summary.samples == N and summary.poses == len(posed) and 0 < len(posed) < N
    for name in ("/cdpr/platform_pose", "/tf", "/cdpr/scene"):
        assert [t for t, _, _ in topics[name]] == [t for t, _, _, _ in posed], name
    for (t, stamp, lengths, status_message), (_, _, pose), (_, _, tf), (_, _, scene) in zip(
            posed, topics["/cdpr/platform_pose"], topics["/tf"], topics["/cdpr/scene"]):
        position = [(lengths[k] - 7.0) * 0.37 for k in range(3)]
        q = mp_quaternion([(lengths[k] - 7.0) * 0.21 for k in range(3, 6)])
        pose, tf, scene = json.loads(pose), json.loads(tf), json.loads(scene)
        timestamp = {"sec": stamp["sec"], "nsec": stamp["nanosec"]}
        assert pose["timestamp"] == tf["timestamp"] == timestamp and pose["frame_id"] == tf["parent_frame_id"] == "world"
        for written in (pose["pose"]["position"], tf["translation"]):
            assert [written[c] for c in "xyz"] == position  # exact: plain arithmetic in the stub
        for written in (pose["pose"]["orientation"], tf["rotation"]):
            got = [written[c] for c in "xyzw"]
            sign = 1 if sum(float(a) * float(b) for a, b in zip(got, q)) > 0 else -1
            assert all(close(g, sign * e) for g, e in zip(got, q)), (t, got)
        # per-cable residuals at the written pose: |length of the pose - measured length|, in mpmath
        residuals = []
        for a, b, measured in zip(geometry.anchors, geometry.platform_points, lengths):
            attached = mp_rotate(q, b)
            d = [mpmath.mpf(float(a[k])) - position[k] - attached[k] for k in range(3)]
            residuals.append(abs(mpmath.sqrt(sum(v * v for v in d)) - mpmath.mpf(measured)))
        assert all(close(w, e, 1e-9) for w, e in zip(status_message["cable_residuals"], residuals)), t
        assert status_message["worst_cable"] == geometry.cable_names[int(np.argmax([float(r) for r in residuals]))]
        points = scene["entities"][0]["lines"][0]["points"]
        assert len(points) == 2 * geometry.num_cables
        for k, (a, b) in enumerate(zip(geometry.anchors, geometry.platform_points)):
            assert [points[2 * k][c] for c in "xyz"] == [float(v) for v in a]
            attached = mp_rotate(q, b)
            assert all(close(points[2 * k + 1][c], position[d] + attached[d]) for d, c in enumerate("xyz")), (t, k)
