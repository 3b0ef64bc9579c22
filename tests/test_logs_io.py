"""MCAP log I/O: simulate -> read back, pose writer read back by independent decoders, damage."""

import io
import json
import os
import re

import mpmath
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer

from cdprkit.errors import LogError
from cdprkit.io import CableLengthLog, PoseLogWriter, read_cable_lengths
from cdprkit.apps import simulate_log
from cdprkit.io.cdr import JointStateDecoder, JointStateEncoder, PoseStampedEncoder, TFMessageEncoder
from cdprkit.io.scene import platform_mesh
from cdprkit.io.schemas import JOINT_STATE, ROS2_MSGDEFS
from cdprkit.model.rotations import angles_xyz, quaternion_from_rotation, rotation_from_quaternion, rotation_xyz

N = 400


def decoded(path):
    """Every message as (topic, schema name, log_time, decoded), by mcap's reader alone."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        out = []
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.message_encoding == "json":
                value = json.loads(message.data)
            else:
                value = reader._decoder_factories[0].decoder_for(channel.message_encoding, schema)(message.data)
            out.append((channel.topic, schema.name, message.log_time, value))
        return out


@pytest.fixture(scope="module", params=["ros2", "json"])
def simulated(request, tmp_path_factory, ipanema3):
    path = tmp_path_factory.mktemp("sim") / f"sim-{request.param}.mcap"
    report = simulate_log(ipanema3, path, samples=N, rate=500.0, format=request.param, seed=3)
    assert report.samples == N and report.messages == 2 * N
    return request.param, path


def true_poses(path, fmt):
    poses = [m for m in decoded(path) if m[0] == "/cdpr/true_pose"]
    times, stamps, positions, quats = [], [], [], []
    for _topic, _schema, log_time, msg in poses:
        times.append(log_time)
        if fmt == "ros2":
            stamps.append((msg.header.stamp.sec, msg.header.stamp.nanosec))
            p, q = msg.pose.position, msg.pose.orientation
        else:
            stamps.append((msg["timestamp"]["sec"], msg["timestamp"]["nsec"]))
            p, q = (type("P", (), msg["pose"]["position"]), type("Q", (), msg["pose"]["orientation"]))
        positions.append([p.x, p.y, p.z])
        quats.append([q.x, q.y, q.z, q.w])
    return times, stamps, np.array(positions), np.array(quats)


def mp_lengths(geometry, position, quaternion):
    """||a_i - r - R(q) b_i|| at 30 digits, R(q) from the unit quaternion (x, y, z, w) as written."""
    with mpmath.workdps(30):
        x, y, z, w = (mpmath.mpf(float(v)) for v in quaternion)
        n = mpmath.sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x / n, y / n, z / n, w / n
        R = mpmath.matrix([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])
        r = mpmath.matrix([mpmath.mpf(float(v)) for v in position])
        out = []
        for a, b in zip(geometry.anchors, geometry.platform_points):
            d = mpmath.matrix([mpmath.mpf(float(v)) for v in a]) - r - R * mpmath.matrix([mpmath.mpf(float(v)) for v in b])
            out.append(float(mpmath.norm(d)))
        return out


def test_simulated_lengths_are_the_ik_of_the_true_poses(simulated, ipanema3):
    fmt, path = simulated
    times, stamps, positions, quats = true_poses(path, fmt)
    samples = list(read_cable_lengths(path, ipanema3))
    assert len(samples) == len(times) == N
    assert [s.log_time for s in samples] == times
    assert [s.stamp for s in samples] == stamps
    assert all(s.problem is None for s in samples)
    assert times[1] - times[0] == 2_000_000  # 500 Hz
    assert stamps[0][0] * 10**9 + stamps[0][1] == times[0]
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1, atol=1e-12)
    lengths = np.array([s.lengths for s in samples])
    # independent of cdprkit's kinematics: the quaternion's matrix and the lengths in mpmath
    expected = np.array([mp_lengths(ipanema3, p, q) for p, q in zip(positions, quats)])
    np.testing.assert_allclose(lengths, expected, rtol=0, atol=1e-9)
    assert lengths.dtype == np.float64 and lengths.shape == (N, ipanema3.num_cables)
    assert np.all(ipanema3.workspace.contains(positions, angles_xyz(rotation_from_quaternion(quats))))
    assert np.max(np.abs(np.diff(positions, axis=0))) < 0.01  # smooth: small steps at 500 Hz


def test_log_metadata_before_reading(simulated, ipanema3):
    fmt, path = simulated
    log = CableLengthLog(path, ipanema3)
    assert log.topic == "/cdpr/joint_states" and log.kind == fmt and log.message_count == N and log.has_summary


def test_noise_is_gaussian_with_the_given_sigma(tmp_path, ipanema3):
    clean, noisy = tmp_path / "a.mcap", tmp_path / "b.mcap"
    simulate_log(ipanema3, clean, samples=2000, seed=1)
    simulate_log(ipanema3, noisy, samples=2000, seed=1, noise=0.002)
    a = np.array([s.lengths for s in read_cable_lengths(clean, ipanema3)])
    b = np.array([s.lengths for s in read_cable_lengths(noisy, ipanema3)])
    assert abs(np.std(b - a) - 0.002) < 0.0002 and abs(np.mean(b - a)) < 0.0002


# --- writer -------------------------------------------------------------------------------------

def random_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n, 3)), rotation_xyz(rng.uniform(-0.5, 0.5, (n, 3)))


def write_poses(out, log_times, stamps, positions, rotations, status=None):
    out.write_samples(log_times, stamps, positions, rotations=rotations, status=status)


def test_ros2_output_read_back_by_mcap_ros2(tmp_path, ipanema3):
    path = tmp_path / "out.mcap"
    positions, rotations = random_poses(21)
    positions[20] = np.nan  # no pose: a status only
    status = {"status": ["unique"] * 20 + ["none"], "message": [""] * 20 + ["x"], "method": "certified",
              "boxes": 4, "enclosure_width": [1e-9] * 20 + [np.nan]}  # fmt: skip
    with PoseLogWriter(path, ipanema3, format="ros2") as out:
        write_poses(out, 1000 + np.arange(21), [(7, i) for i in range(21)], positions, rotations, status)
    with open(path, "rb") as f:
        assert make_reader(f).get_header().profile == "ros2"
    messages = decoded(path)
    poses = [m for m in messages if m[0] == "/cdpr/platform_pose"]
    tfs = [m for m in messages if m[0] == "/tf"]
    statuses = [m for m in messages if m[0] == "/cdpr/fk_status"]
    assert len(poses) == len(tfs) == 20 and len(statuses) == 21
    assert {m[1] for m in poses} == {"geometry_msgs/msg/PoseStamped"} and {m[1] for m in tfs} == {"tf2_msgs/msg/TFMessage"}
    for i, (_, _, log_time, msg) in enumerate(poses):
        assert log_time == 1000 + i
        assert msg.header.frame_id == ipanema3.frame and (msg.header.stamp.sec, msg.header.stamp.nanosec) == (7, i)
        p, q = msg.pose.position, msg.pose.orientation
        np.testing.assert_allclose([p.x, p.y, p.z], positions[i], atol=1e-15)
        assert abs(np.linalg.norm([q.x, q.y, q.z, q.w]) - 1) < 1e-12
        np.testing.assert_allclose(rotation_from_quaternion([q.x, q.y, q.z, q.w]), rotations[i], atol=1e-12)
        transform = tfs[i][3].transforms[0]
        assert transform.header.frame_id == ipanema3.frame and transform.child_frame_id == "platform"
        assert transform.transform.translation.x == p.x and transform.transform.rotation.w == q.w
    first, last = statuses[0][3], statuses[-1][3]
    assert statuses[0][1] == "cdprkit_msgs/msg/FkStatus"
    assert (first.status, first.method, first.boxes, first.enclosure_width, first.iterations) == ("unique", "certified", 4, 1e-9, -1)
    assert (last.status, last.message, last.header.stamp.nanosec) == ("none", "x", 20) and np.isnan(last.enclosure_width)
    assert len(last.cable_residuals) == ipanema3.num_cables and np.isnan(last.max_cable_residual)


def test_foxglove_output_read_back_as_plain_json(tmp_path, ipanema3):
    path = tmp_path / "out.mcap"
    positions, rotations = random_poses(5)
    with PoseLogWriter(path, ipanema3, format="foxglove") as out:
        write_poses(out, np.arange(5), [(3, 500 + i) for i in range(5)], positions, rotations, {"status": ["unique"] * 5})
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
    kinds = {c.topic: (c.message_encoding, summary.schemas[c.schema_id]) for c in summary.channels.values()}
    assert {t: (e, s.name, s.encoding) for t, (e, s) in kinds.items()} == {
        "/cdpr/platform_pose": ("json", "foxglove.PoseInFrame", "jsonschema"),
        "/tf": ("json", "foxglove.FrameTransform", "jsonschema"),
        "/cdpr/scene": ("json", "foxglove.SceneUpdate", "jsonschema"),
        "/cdpr/fk_status": ("json", "cdprkit_msgs/msg/FkStatus", "jsonschema"),
    }
    for _, schema in kinds.values():
        assert json.loads(schema.data)["title"] == schema.name
    messages = decoded(path)
    poses = [m[3] for m in messages if m[0] == "/cdpr/platform_pose"]
    tfs = [m[3] for m in messages if m[0] == "/tf"]
    scenes = [m[3] for m in messages if m[0] == "/cdpr/scene"]
    assert len(poses) == len(tfs) == len(scenes) == 5
    for i in range(5):
        assert poses[i]["timestamp"] == {"sec": 3, "nsec": 500 + i} and poses[i]["frame_id"] == ipanema3.frame
        q = poses[i]["pose"]["orientation"]
        assert abs(np.linalg.norm([q["x"], q["y"], q["z"], q["w"]]) - 1) < 1e-12
        assert quaternion_from_rotation(rotations[i]) == pytest.approx([q["x"], q["y"], q["z"], q["w"]], abs=1e-12)
        assert tfs[i]["parent_frame_id"] == ipanema3.frame and tfs[i]["child_frame_id"] == "platform"
        t = tfs[i]["translation"]
        assert [t["x"], t["y"], t["z"]] == pytest.approx(positions[i].tolist(), abs=1e-12)
        cables, platform, enclosure = scenes[i]["entities"]
        assert cables["frame_id"] == ipanema3.frame and platform["frame_id"] == "platform" and platform["frame_locked"]
        assert enclosure["id"] == "enclosure" and enclosure["cubes"] == []  # no enclosure given: no box
        line = cables["lines"][0]
        assert line["type"] == 2 and len(line["points"]) == 2 * ipanema3.num_cables
        points = np.array([[p["x"], p["y"], p["z"]] for p in line["points"]])
        np.testing.assert_allclose(points[0::2], ipanema3.anchors, atol=1e-12)
        attach = (rotations[i] @ ipanema3.platform_points.T).T + positions[i]
        np.testing.assert_allclose(points[1::2], attach, atol=1e-12)
        lengths = np.linalg.norm(points[0::2] - points[1::2], axis=1)
        np.testing.assert_allclose(lengths, ipanema3.inverse_kinematics(positions[i], rotations[i]), atol=1e-12)
        assert len(platform["triangles"][0]["points"]) % 3 == 0 and platform["lines"][0]["points"]


def test_platform_mesh_of_a_box_and_of_a_planar_platform():
    box = np.array([[x, y, z] for x in (0, 1) for y in (0, 2) for z in (0, 3)], dtype=float)
    pts, triangles, edges = platform_mesh(box)
    assert len(pts) == 8 and len(triangles) == 12 and len(edges) == 12
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0]], dtype=float)
    pts, triangles, edges = platform_mesh(square)
    assert len(triangles) == 2 and len(edges) == 4


def test_existing_output_is_refused_without_force_and_replaced_with_it(tmp_path, ipanema3):
    path = tmp_path / "out.mcap"
    path.write_bytes(b"old")
    with pytest.raises(LogError, match="already exists; use --force"):
        PoseLogWriter(path, ipanema3)
    assert path.read_bytes() == b"old"
    with PoseLogWriter(path, ipanema3, force=True) as out:
        out.write_samples([1], [(0, 1)], [[np.nan] * 3], [[0, 0, 0, 1.0]], status={"status": ["none"]})
    assert path.read_bytes()[:8] == b"\x89MCAP0\r\n"
    assert os.listdir(tmp_path) == ["out.mcap"]


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_an_interrupted_writer_leaves_no_file(tmp_path, ipanema3, error):
    path = tmp_path / "out.mcap"
    with pytest.raises(error):
        with PoseLogWriter(path, ipanema3, format="foxglove") as out:
            out.write_samples([1], [(0, 1)], [[0, 0, 1]], rotations=[np.eye(3)])
            raise error("stop")
    assert os.listdir(tmp_path) == []
    with pytest.raises(error):
        simulate_log(ipanema3, path, samples=10, progress=lambda n: (_ for _ in ()).throw(error("stop")))
    assert os.listdir(tmp_path) == []


def test_writer_rejects_a_non_finite_pose(tmp_path, ipanema3):
    with PoseLogWriter(tmp_path / "o.mcap", ipanema3) as out:
        with pytest.raises(ValueError, match="not finite"):
            out.write_samples([1], [(0, 0)], [[0, 0, 1]], [[np.nan, 0, 0, 1]])


# --- CDR -----------------------------------------------------------------------------------------

def generic(type_name, msg):
    """msg (a dict) as CDR by mcap-ros2-support's public writer, cut back out of its MCAP file."""
    out = io.BytesIO()
    writer = Ros2Writer(out)
    writer.write_message("/t", writer.register_msgdef(type_name, ROS2_MSGDEFS[type_name]), msg, log_time=1)
    writer.finish()
    ((_, _, message),) = make_reader(io.BytesIO(out.getvalue())).iter_messages()
    return message.data


def test_fast_cdr_encoders_match_mcap_ros2_byte_for_byte():
    stamp = {"sec": 5, "nanosec": 7}
    for frame in ["", "w", "world", "odom_123"]:
        pose = {"position": {"x": 1.0, "y": -2.0, "z": 3.5}, "orientation": {"x": 0.0, "y": 0.6, "z": 0.0, "w": 0.8}}
        assert PoseStampedEncoder(frame).encode(5, 7, 1.0, -2.0, 3.5, 0.0, 0.6, 0.0, 0.8) == generic(
            "geometry_msgs/msg/PoseStamped", {"header": {"stamp": stamp, "frame_id": frame}, "pose": pose}
        )
        tf = {"translation": pose["position"], "rotation": pose["orientation"]}
        for child in ["p", "platform", "abc"]:
            assert TFMessageEncoder(frame, child).encode(5, 7, 1.0, -2.0, 3.5, 0.0, 0.6, 0.0, 0.8) == generic(
                "tf2_msgs/msg/TFMessage",
                {"transforms": [{"header": {"stamp": stamp, "frame_id": frame}, "child_frame_id": child, "transform": tf}]},
            )
        names = ["a", "bb", frame + "ccc", "dddd", "e", "f7"]
        joint = {"header": {"stamp": stamp, "frame_id": frame}, "name": names, "position": [1.0, 2, 3, 4, 5, 6.5], "velocity": [], "effort": []}
        data = generic(JOINT_STATE, joint)
        assert JointStateEncoder(names, frame).encode(5, 7, [1.0, 2, 3, 4, 5, 6.5]) == data
        decoder = JointStateDecoder()
        for _ in range(2):  # the second decode takes the cached path
            assert decoder.decode(data) == (5, 7, names, (1.0, 2, 3, 4, 5, 6.5))


def test_fast_decoder_handles_velocity_effort_and_changing_names():
    def encode(msg):
        return generic(JOINT_STATE, msg)

    decoder = JointStateDecoder()
    for names in (["x", "y"], ["x", "y"], ["long_name", "y", "z"], ["x", "y"]):
        values = [float(len(n)) for n in names]
        msg = {"header": {"stamp": {"sec": 1, "nanosec": 2}, "frame_id": "f"}, "name": names, "position": values,
               "velocity": values, "effort": [9.0]}  # fmt: skip
        assert decoder.decode(encode(msg)) == (1, 2, names, tuple(values))
    with pytest.raises(ValueError):
        decoder.decode(b"\x00\x00\x00\x00" + bytes(20))  # big-endian: declined


# --- reader: names, values, channels, damage -----------------------------------------------------

def write_joint_states(path, messages, topic="/joints", more_topics=()):
    """A ROS 2 log written by mcap-ros2-support (an encoder independent of cdprkit's)."""
    with Ros2Writer(str(path)) as writer:
        schema = writer.register_msgdef(JOINT_STATE, ROS2_MSGDEFS[JOINT_STATE])
        for t in (topic, *more_topics):
            for i, (names, position) in enumerate(messages):
                msg = {"header": {"stamp": {"sec": 1, "nanosec": i}, "frame_id": ""}, "name": names,
                       "position": position, "velocity": [], "effort": []}  # fmt: skip
                writer.write_message(t, schema, msg, log_time=100 + i)
    return path


def cables(geometry, order=None):
    names = list(geometry.cable_names)
    return [names[i] for i in order] if order else names


def test_names_are_matched_in_any_order(tmp_path, ipanema3):
    names = cables(ipanema3)
    shuffled = names[::-1]
    path = write_joint_states(tmp_path / "a.mcap", [(shuffled, [float(n[-1]) for n in shuffled])] * 3)
    samples = list(read_cable_lengths(path, ipanema3))
    assert len(samples) == 3
    np.testing.assert_array_equal(samples[0].lengths, [float(n[-1]) for n in names])
    assert samples[1].stamp == (1, 1) and samples[2].log_time == 102


@pytest.mark.parametrize(
    "change, expected",
    [
        (lambda n: n[:2] + n[3:], "missing cable(s) cable_3"),
        (lambda n: n + ["cable_9"], "unknown name(s) cable_9"),
        (lambda n: ["winch_1"] + n[1:], "missing cable(s) cable_1; unknown name(s) winch_1"),
    ],
)
def test_a_log_wide_name_mismatch_is_an_error_listing_the_cables(tmp_path, ipanema3, change, expected):
    names = change(cables(ipanema3))
    path = write_joint_states(tmp_path / "a.mcap", [(names, [5.0] * len(names))] * 2)
    with pytest.raises(LogError, match="do not match geometry 'ipanema3-wek'") as info:
        list(read_cable_lengths(path, ipanema3))
    assert expected in str(info.value) and "geometry cables: cable_1, cable_2" in str(info.value)


def test_bad_samples_get_a_problem_and_the_others_go_on(tmp_path, ipanema3):
    names = cables(ipanema3)
    good = [5.0] * 8
    nan = good[:3] + [float("nan")] + good[4:]
    negative = good[:1] + [-0.5] + good[2:]
    infinite = good[:2] + [float("inf")] + good[3:]
    messages = [(names, good), (names, nan), (names, negative), (names[1:], good[1:]), (names, good[:7]), (names, good),
                (names, infinite)]  # fmt: skip
    path = write_joint_states(tmp_path / "a.mcap", messages)
    samples = list(read_cable_lengths(path, ipanema3))
    assert len(samples) == 7
    problems = [s.problem for s in samples]
    assert problems[0] is None and problems[5] is None
    assert problems[1] == "invalid cable length(s): cable_4 = nan"
    assert problems[2] == "invalid cable length(s): cable_2 = -0.5 < 0"
    assert problems[3] == "missing cable(s) cable_1" and np.isnan(samples[3].lengths[0]) and samples[3].lengths[1] == 5.0
    assert problems[4] == "7 positions for 8 names"
    assert problems[6] == "invalid cable length(s): cable_3 = inf"


def test_several_channels_need_a_topic(tmp_path, ipanema3):
    names = cables(ipanema3)
    path = write_joint_states(tmp_path / "a.mcap", [(names, [5.0] * 8)] * 2, topic="/a", more_topics=["/b"])
    with pytest.raises(LogError, match="several joint-state channels, choose one with --topic") as info:
        CableLengthLog(path, ipanema3)
    assert "/a (sensor_msgs/msg/JointState, cdr encoding)" in str(info.value) and "/b (" in str(info.value)
    assert len(list(read_cable_lengths(path, ipanema3, topic="/b"))) == 2
    with pytest.raises(LogError, match="no channel on topic '/c'.*\n  /a .*\n  /b "):
        CableLengthLog(path, ipanema3, topic="/c")


def test_a_log_without_joint_states_lists_its_channels(tmp_path, ipanema3):
    path = tmp_path / "poses.mcap"
    with PoseLogWriter(path, ipanema3) as out:
        out.write_samples([1], [(0, 1)], [[np.nan] * 3], [[0, 0, 0, 1.0]], status={"status": ["x"]})
    with pytest.raises(LogError, match="no sensor_msgs/msg/JointState channel.*\n  /cdpr/fk_status"):
        CableLengthLog(path, ipanema3)
    with pytest.raises(LogError, match="'/cdpr/fk_status' is not a supported joint-state channel"):
        CableLengthLog(path, ipanema3, topic="/cdpr/fk_status")
    not_mcap = tmp_path / "x.mcap"
    not_mcap.write_text("hello")
    with pytest.raises(LogError, match="not an MCAP file"):
        CableLengthLog(not_mcap, ipanema3)


def test_json_reader_accepts_nsec_and_schemaless_channels_when_named(tmp_path, ipanema3):
    from mcap.writer import Writer

    path = tmp_path / "j.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        channel = writer.register_channel("/lengths", "json", 0)
        for i in range(3):
            msg = {"header": {"stamp": {"sec": 2, "nsec": i}}, "name": cables(ipanema3), "position": [4.0] * 8}
            writer.add_message(channel, 10 + i, json.dumps(msg).encode(), 10 + i)
        writer.add_message(channel, 20, b"{not json", 20)
        writer.finish()
    with pytest.raises(LogError, match="no sensor_msgs/msg/JointState channel"):
        CableLengthLog(path, ipanema3)
    samples = list(read_cable_lengths(path, ipanema3, topic="/lengths"))
    assert [s.stamp for s in samples[:3]] == [(2, 0), (2, 1), (2, 2)] and samples[0].lengths.tolist() == [4.0] * 8
    assert samples[3].problem.startswith("cannot decode message")


@pytest.fixture(scope="module")
def full_log(tmp_path_factory, ipanema3):
    path = tmp_path_factory.mktemp("damage") / "full.mcap"
    simulate_log(ipanema3, path, samples=3000, seed=5)
    return path, list(read_cable_lengths(path, ipanema3))


@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.9, 0.999])
def test_a_truncated_log_yields_every_readable_message_then_says_where_it_broke(tmp_path, ipanema3, full_log, fraction):
    path, complete = full_log
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    samples = []
    log = CableLengthLog(cut, ipanema3)  # cdprkit writes its channels before the first chunk
    assert not log.has_summary and log.message_count is None
    with pytest.raises(LogError, match=r"damaged:\n  \S+cut.mcap: bytes? \d+") as info:
        for sample in log:
            samples.append(sample)
    assert f"\n{len(samples)} messages on /cdpr/joint_states were read" in str(info.value)
    assert log.messages_read == len(samples)
    assert len(samples) <= len(complete)
    assert len(samples) > 0 or fraction < 0.5  # none only when cut inside the first compressed block
    if fraction > 0.99:  # only the summary is gone: every message is there
        assert len(samples) == len(complete)
    for got, want in zip(samples, complete):
        assert got.log_time == want.log_time and np.array_equal(got.lengths, want.lengths)


def test_a_log_cut_before_its_first_channel_is_a_clean_error(tmp_path, ipanema3, full_log):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full_log[0].read_bytes()[:40])
    with pytest.raises(LogError, match="(?s)no sensor_msgs/msg/JointState channel.*breaks at bytes? 8"):
        CableLengthLog(cut, ipanema3)


def test_a_log_cut_inside_a_chunk_holding_its_channel_is_a_clean_error(tmp_path, ipanema3):
    # mcap's own writer puts Schema and Channel records inside the first chunk
    path = write_joint_states(tmp_path / "a.mcap", [(cables(ipanema3), [5.0] * 8)] * 20)
    with open(path, "rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[0]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: chunk.chunk_start_offset + 60])  # a few bytes into its zstd frame
    with pytest.raises(LogError, match=r"(?s)no sensor_msgs/msg/JointState channel.*breaks at bytes \d+-\d+ \(Chunk record\)"):
        CableLengthLog(cut, ipanema3)


def test_record_reader_reads_what_mcap_reads_and_a_prefix_of_it_when_cut(tmp_path, full_log):
    from mcap.reader import NonSeekingReader

    from cdprkit.io.records import MessageRun, RecordReader

    def flat(reader):
        out = []
        for record in reader:
            if isinstance(record, MessageRun):
                out += [(int(record.channels[i]), int(record.log_times[i]), bytes(record.message(i).data))
                        for i in range(len(record))]  # fmt: skip
        return out, reader.damage

    data = full_log[0].read_bytes()
    with open(full_log[0], "rb") as f:
        oracle = [(c.id, m.log_time, m.data) for _, c, m in NonSeekingReader(f).iter_messages(log_time_order=False)]
    assert len(oracle) == 6000  # 2 messages a sample
    for cut in (len(data), len(data) // 2, 2000):
        path = tmp_path / f"cut{cut}.mcap"
        path.write_bytes(data[:cut])
        messages, damage = flat(RecordReader(path))
        assert messages == oracle[: len(messages)] and (damage == []) == (cut == len(data))
        assert len(messages) == 6000 if cut == len(data) else len(messages) < 6000


def _joint_state_rows(names, good):
    """60 messages: good ones and every kind of bad one, some runs of the same layout, some not."""
    rows = []
    for i in range(60):
        values = [v + 1e-3 * i for v in good]
        kind = i % 12
        if kind == 3:
            values[2] = float("nan")
        elif kind == 5:
            values[4] = -1.0
        elif kind == 7:  # a cable missing: other names, other layout
            rows.append((names[:2] + names[3:], values[:2] + values[3:], []))
            continue
        elif kind == 9:  # velocity given: another message size, the same layout up to `position`
            rows.append((names, values, [0.5] * len(names)))
            continue
        elif kind == 11:  # names in another order
            rows.append((names[::-1], values[::-1], []))
            continue
        rows.append((names, values, []))
    return rows


def _write_rows(path, rows, fmt, chunk_size):
    """rows as /joints (and every 4th also on /other), ROS 2 by mcap-ros2-support or JSON."""
    if fmt == "ros2":
        with Ros2Writer(str(path), chunk_size=chunk_size) as writer:
            schema = writer.register_msgdef(JOINT_STATE, ROS2_MSGDEFS[JOINT_STATE])
            for i, (n, position, velocity) in enumerate(rows):
                msg = {"header": {"stamp": {"sec": 3, "nanosec": i}, "frame_id": "f"}, "name": n, "position": position,
                       "velocity": velocity, "effort": []}  # fmt: skip
                for topic in ("/joints", "/other") if i % 4 == 0 else ("/joints",):
                    writer.write_message(topic, schema, msg, log_time=100 + i)
        return
    from mcap.writer import Writer

    with open(path, "wb") as f:
        writer = Writer(f, chunk_size=chunk_size)
        writer.start()
        schema = writer.register_schema(JOINT_STATE, "jsonschema", b"{}")
        channels = {t: writer.register_channel(t, "json", schema) for t in ("/joints", "/other")}
        for i, (n, position, velocity) in enumerate(rows):
            stamp = {"sec": 3, "nsec": i} if i % 2 else {"sec": 3, "nanosec": i}
            position = [None if v != v else v for v in position]  # NaN as JSON null
            data = json.dumps({"header": {"stamp": stamp}, "name": n, "position": position, "velocity": velocity}).encode()
            if i == 13:
                data = b'{"name": [broken'
            for topic in ("/joints", "/other") if i % 4 == 0 else ("/joints",):
                writer.add_message(channels[topic], 100 + i, data, 100 + i)
        writer.finish()


@pytest.mark.parametrize("fmt, chunk_size", [("ros2", 1 << 20), ("ros2", 700), ("json", 1 << 20)])
def test_batched_decoding_gives_what_message_by_message_decoding_gives(tmp_path, ipanema3, monkeypatch, fmt, chunk_size):
    from cdprkit.io.reader import _Samples

    names = cables(ipanema3)
    path = tmp_path / "a.mcap"
    _write_rows(path, _joint_state_rows(names, [5.0 + 0.1 * k for k in range(8)]), fmt, chunk_size)
    batched = list(read_cable_lengths(path, ipanema3, topic="/joints"))
    monkeypatch.setattr(_Samples, "MIN_RUN", 10**9)  # message by message only
    single = list(read_cable_lengths(path, ipanema3, topic="/joints"))
    assert len(batched) == len(single) == 60
    for a, b in zip(batched, single):
        assert (a.log_time, a.stamp, a.problem) == (b.log_time, b.stamp, b.problem)
        np.testing.assert_array_equal(a.lengths, b.lengths)
        assert isinstance(a.log_time, int) and all(isinstance(v, int) for v in a.stamp) and a.lengths.dtype == np.float64
    problems = [s.problem for s in batched]
    assert problems[3] == "invalid cable length(s): cable_3 = nan" and problems[5] == "invalid cable length(s): cable_5 = -1 < 0"
    assert problems[7] == "missing cable(s) cable_3" and problems[9] is None and problems[11] is None
    broken = fmt == "json"  # message 13: not JSON
    assert sum(p is None for p in problems) == 60 - 15 - broken
    assert not broken or problems[13].startswith("cannot decode message")
    np.testing.assert_allclose(batched[11].lengths, [5.0 + 0.1 * k + 0.011 for k in range(8)], rtol=0, atol=1e-12)
    assert batched[20].stamp == (3, 20) and batched[21].stamp == (3, 21) and batched[20].log_time == 120


def test_json_reading_with_orjson_reads_what_json_alone_reads(tmp_path, ipanema3, monkeypatch):
    """orjson where it agrees with json.loads, json where it does not (NaN, 1e400, integers past
    64 bits, non-string names, other encodings, broken messages): the same samples and problems."""
    from mcap.writer import Writer

    from cdprkit.io import reader

    names = cables(ipanema3)
    # Numbers that parse exactly: earlier tests (codac's import) can leave this process rounding
    # upwards, where json's and orjson's parsers may differ in the last bit of inexact ones.
    good = [5.0 + 0.125 * k for k in range(8)]
    big, bigger = str(2**70), str(2**70 + 1)  # past 64 bits: exact as a double, and not

    def message(stamp='{"sec": 3, "nanosec": 1}', position=None, name=None):
        position = position or ", ".join(map(repr, good))
        name = name or ", ".join(json.dumps(n) for n in names)
        return f'{{"header": {{"stamp": {stamp}}}, "name": [{name}], "position": [{position}]}}'.encode()

    odd = [
        message(position="NaN, " + ", ".join(map(repr, good[1:]))),
        message(position="1e400, " + ", ".join(map(repr, good[1:]))),
        message(position=big + ", " + ", ".join(map(repr, good[1:]))),
        message(stamp='{"sec": ' + bigger + ', "nanosec": 1}'),
        message(stamp='{"sec": 3.5, "nsec": 2}'),
        message(name=", ".join(json.dumps(n) for n in names[:-1]) + ", " + bigger),
        message(position="null, " + ", ".join(map(repr, good[1:]))),
        message().decode().encode("utf-16"),
        b"\xef\xbb\xbf" + message(),  # UTF-8 with a byte order mark
        b'{"name": [broken',
        b"[1, 2]",
        message(stamp='{"sec": 3, "nanosec": 1}, "x": "\\ud800"'),  # a lone surrogate
    ]
    path = tmp_path / "odd.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        channel = writer.register_channel("/joints", "json", writer.register_schema(JOINT_STATE, "jsonschema", b"{}"))
        for i in range(60):
            data = odd[i // 5] if i % 5 == 2 and i // 5 < len(odd) else message(stamp=f'{{"sec": 3, "nanosec": {i}}}')
            writer.add_message(channel, 100 + i, data, 100 + i)
        writer.finish()
    fast = list(read_cable_lengths(path, ipanema3))
    monkeypatch.setattr(reader, "orjson", None)
    plain = list(read_cable_lengths(path, ipanema3))
    assert len(fast) == len(plain) == 60
    for a, b in zip(fast, plain):
        assert (a.log_time, a.stamp, a.problem) == (b.log_time, b.stamp, b.problem)
        assert type(a.stamp[0]) is int and type(a.stamp[1]) is int
        np.testing.assert_array_equal(a.lengths, b.lengths)
    problems = [s.problem for s in fast]
    assert problems[2] == problems[32] == "invalid cable length(s): cable_1 = nan"
    assert fast[7].lengths[0] == np.inf and problems[7] == "invalid cable length(s): cable_1 = inf"
    assert fast[12].lengths[0] == 2**70 and fast[17].stamp == (2**70 + 1, 1) and fast[22].stamp == (3, 2)
    assert problems[27] == f"missing cable(s) cable_8; unknown name(s) {bigger}"
    assert problems[37] is None and problems[42] is None and problems[47].startswith("cannot decode message: Expecting")
    assert problems[52].startswith("cannot decode message") and problems[57] is None
    assert sum(p is None for p in problems) == 60 - 6


def _chunks_holding(path, start, end, topic):
    """Messages on `topic` in the chunks of an intact file that overlap bytes [start, end), by mcap's reader."""
    from mcap.reader import SeekingReader, breakup_chunk
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    with open(path, "rb") as f:
        summary = SeekingReader(f).get_summary()
    ids = {c.id for c in summary.channels.values() if c.topic == topic}
    data = path.read_bytes()
    lost = []
    for index in summary.chunk_indexes:
        a, b = index.chunk_start_offset, index.chunk_start_offset + index.chunk_length
        if a < end and start < b:
            chunk = next(StreamReader(io.BytesIO(data[a:b]), skip_magic=True, emit_chunks=True).records)
            assert isinstance(chunk, Chunk)
            for record in breakup_chunk(chunk):
                if getattr(record, "channel_id", None) in ids:
                    lost.append(record.log_time)
    return lost


def test_corrupt_bytes_lose_only_the_chunk_they_are_in(tmp_path, ipanema3):
    path = tmp_path / "full.mcap"
    simulate_log(ipanema3, path, samples=20_000, seed=5)
    complete = list(read_cable_lengths(path, ipanema3))
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = bytes(range(64))
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    lost = _chunks_holding(path, middle, middle + 64, "/cdpr/joint_states")
    assert 0 < len(lost) < 4000  # one chunk: 1 MiB of records, ~3,000 samples
    log = CableLengthLog(bad, ipanema3)
    samples = []
    with pytest.raises(LogError, match=r"damaged:\n  \S+bad.mcap: bytes (\d+)-(\d+) \(Chunk record\): (chunk fails its CRC|cannot decompress)") as info:
        for sample in log:
            samples.append(sample)
    start, end = map(int, re.search(r"bytes (\d+)-(\d+)", str(info.value)).groups())
    assert start <= middle and middle + 64 <= end
    assert f"({len(lost)} samples lost)" in str(info.value)
    assert f"{20_000 - len(lost)} messages on /cdpr/joint_states were read, {len(lost)} lost" in str(info.value)
    lost_times = set(lost)
    kept = [s for s in complete if s.log_time not in lost_times]
    assert len(samples) == len(kept) == 20_000 - len(lost)
    assert all(a.log_time == b.log_time and np.array_equal(a.lengths, b.lengths) for a, b in zip(samples, kept))


def test_a_corrupt_record_header_is_skipped_to_the_next_chunk(tmp_path, ipanema3):
    path = tmp_path / "full.mcap"
    simulate_log(ipanema3, path, samples=10_000, seed=5)
    complete = list(read_cable_lengths(path, ipanema3))
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) >= 3
    data = bytearray(path.read_bytes())
    second = chunks[1].chunk_start_offset
    data[second : second + 9] = b"\x42" + (2**60).to_bytes(8, "little")  # opcode and length of a chunk destroyed
    for summary in (True, False):  # resumed through the chunk index, and by a search without one
        bad = tmp_path / f"bad{summary}.mcap"
        bad.write_bytes(bytes(data) if summary else bytes(data[: chunks[-1].chunk_start_offset + chunks[-1].chunk_length]))
        samples = []
        with pytest.raises(LogError, match=r"corrupt record header.*resumed at byte (\d+)") as info:
            for sample in CableLengthLog(bad, ipanema3):
                samples.append(sample)
        assert f"resumed at byte {chunks[2].chunk_start_offset}" in str(info.value)
        lost = _chunks_holding(path, second, second + 1, "/cdpr/joint_states")
        lost_times = set(lost)
        kept = [s for s in complete if s.log_time not in lost_times]
        assert [s.log_time for s in samples] == [s.log_time for s in kept]
