"""rosbag2 folders in and out, checked against `rosbags` (an independent rosbag2 reader and writer)."""

import os
import shutil

import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

from cdprkit.apps import simulate_log, solve_log
from cdprkit.cli import cli
from cdprkit.errors import LogError
from cdprkit.io import CableLengthLog, read_cable_lengths
from cdprkit.model.rotations import rotation_from_quaternion

TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)
N = 120


def write_bag(folder, geometry, samples, version=8):
    """A rosbag2 folder (one MCAP file) of JointStates on /joint_states, written by rosbags."""
    JointState = TYPESTORE.types["sensor_msgs/msg/JointState"]
    Header = TYPESTORE.types["std_msgs/msg/Header"]
    Time = TYPESTORE.types["builtin_interfaces/msg/Time"]
    with Writer(folder, version=version, storage_plugin=StoragePlugin.MCAP) as writer:
        connection = writer.add_connection("/joint_states", JointState.__msgtype__, typestore=TYPESTORE)
        for sample in samples:
            sec, nanosec = sample.stamp
            msg = JointState(header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=""), name=list(geometry.cable_names),
                             position=np.array(sample.lengths), velocity=np.array([], dtype=float),
                             effort=np.array([], dtype=float))  # fmt: skip
            writer.write(connection, sample.log_time, TYPESTORE.serialize_cdr(msg, JointState.__msgtype__))
    return folder


def split_bag(folder, geometry, samples, at):
    """One rosbag2 folder of two MCAP files (as `ros2 bag record --max-bag-size` writes it): two
    rosbags bags, their files moved into one folder, one metadata.yaml listing both in order."""
    parts = [write_bag(folder.parent / f"{folder.name}-part{i}", geometry, chunk) for i, chunk in
             enumerate((samples[:at], samples[at:]))]  # fmt: skip
    folder.mkdir()
    infos = []
    for i, part in enumerate(parts):
        info = yaml.safe_load((part / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        (name,) = info["relative_file_paths"]
        os.replace(part / name, folder / f"{folder.name}_{i}.mcap")
        shutil.rmtree(part)
        infos.append(info)
    merged = dict(infos[0])
    merged["relative_file_paths"] = [f"{folder.name}_{i}.mcap" for i in range(2)]
    merged["files"] = [{**info["files"][0], "path": f"{folder.name}_{i}.mcap"} for i, info in enumerate(infos)]
    merged["message_count"] = sum(info["message_count"] for info in infos)
    topics = merged["topics_with_message_count"] = [dict(t) for t in infos[0]["topics_with_message_count"]]
    topics[0]["message_count"] = merged["message_count"]
    (folder / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": merged}))
    return folder


@pytest.fixture(scope="module")
def samples(tmp_path_factory, ipanema3_bundle):
    log = tmp_path_factory.mktemp("sim") / "sim.mcap"
    simulate_log(ipanema3_bundle.geometry, log, samples=N, seed=9)
    return list(read_cable_lengths(log, ipanema3_bundle.geometry))


def decoded_mcap(path):
    """{topic: {log time: message}} of an MCAP file, by mcap-ros2-support."""
    factory = DecoderFactory()
    out = {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            out.setdefault(channel.topic, {})[message.log_time] = factory.decoder_for("cdr", schema)(message.data)
    return out


def read_bag(folder):
    """Every message of a bag by rosbags, decoded with the definitions stored in the bag itself."""
    store = get_typestore(Stores.EMPTY)
    with Reader(folder) as reader:
        for connection in reader.connections:
            store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        out = {}
        for connection, timestamp, raw in reader.messages():
            out.setdefault(connection.topic, {})[timestamp] = store.deserialize_cdr(raw, connection.msgtype)
        return out, {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}, reader


def test_a_bag_written_by_rosbags_reads_like_its_mcap_file(tmp_path, ipanema3_bundle, samples):
    geometry = ipanema3_bundle.geometry
    bag = write_bag(tmp_path / "run1", geometry, samples)
    log = CableLengthLog(bag, geometry)
    assert log.topic == "/joint_states" and log.message_count == N
    got = list(log)
    assert [s.log_time for s in got] == [s.log_time for s in samples]
    assert all(np.array_equal(a.lengths, b.lengths) and a.stamp == b.stamp for a, b in zip(got, samples))
    (mcap,) = [p for p in bag.iterdir() if p.suffix == ".mcap"]
    assert [s.log_time for s in read_cable_lengths(mcap, geometry)] == [s.log_time for s in samples]


def test_a_split_bag_is_solved_as_one_log(tmp_path, ipanema3_bundle, samples):
    bag = split_bag(tmp_path / "run2", ipanema3_bundle.geometry, samples, at=N // 2 + 7)
    expected = []
    summary = solve_log(ipanema3_bundle, bag, tmp_path / "out.mcap", chunk=50, expect=expected.append)
    assert expected == [N]  # the progress bar's total: the whole bag
    assert summary.samples == summary.poses == N and summary.counts == {"unique": N} and summary.input_error is None
    # tracking runs across the split: a chunk straddles it, and about half of all samples are tracked
    assert summary.tracked >= N // 2 - 3
    reference = solve_log(ipanema3_bundle, tmp_path / "run2" / "run2_0.mcap", tmp_path / "first.mcap")
    assert reference.samples == N // 2 + 7 and reference.input_error is None


def test_a_bag_with_a_missing_split_solves_what_is_there_and_says_what_is_missing(tmp_path, ipanema3_bundle, samples):
    bag = split_bag(tmp_path / "run3", ipanema3_bundle.geometry, samples, at=40)
    (bag / "run3_0.mcap").unlink()
    out = tmp_path / "out.mcap"
    result = CliRunner().invoke(cli, ["solve", str(ipanema3_bundle.path), str(bag), "-o", str(out), "--no-progress"])
    assert result.exit_code == 1, result.output
    assert f"{bag / 'run3_0.mcap'}: missing" in result.output
    assert f"{N - 40} messages on /joint_states were read" in result.output
    assert "Traceback" not in result.output and out.exists()
    with pytest.raises(LogError, match="no such file|missing"):
        (bag / "run3_1.mcap").unlink()
        CableLengthLog(bag, ipanema3_bundle.geometry)


def test_the_output_bag_is_read_back_by_rosbags(tmp_path, ipanema3_bundle, samples):
    bag = write_bag(tmp_path / "run4", ipanema3_bundle.geometry, samples)
    out = tmp_path / "solved"
    result = CliRunner().invoke(cli, ["solve", str(ipanema3_bundle.path), str(bag), "-o", str(out), "--bag", "--no-progress"])
    assert result.exit_code == 0, result.output
    assert sorted(os.listdir(out)) == ["metadata.yaml", "solved_0.mcap"]
    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] in (8, 9) and info["storage_identifier"] == "mcap" and info["relative_file_paths"] == ["solved_0.mcap"]
    messages, connections, _ = read_bag(out)
    assert connections == {"/cdpr/platform_pose": ("geometry_msgs/msg/PoseStamped", N), "/tf": ("tf2_msgs/msg/TFMessage", N),
                           "/cdpr/fk_status": ("cdprkit_msgs/msg/FkStatus", N)}  # fmt: skip
    for topic in info["topics_with_message_count"]:
        qos = yaml.safe_load(topic["topic_metadata"]["offered_qos_profiles"])
        assert qos[0]["reliability"] == 1 and qos[0]["depth"] == 10
    # the same poses and statuses as the single-file output, decoded by mcap-ros2-support there
    single = tmp_path / "single.mcap"
    solve_log(ipanema3_bundle, bag, single)
    reference = decoded_mcap(single)
    for t, msg in messages["/cdpr/platform_pose"].items():
        p, q = msg.pose.position, msg.pose.orientation
        ref = reference["/cdpr/platform_pose"][t].pose
        assert [p.x, p.y, p.z, q.x, q.y, q.z, q.w] == [ref.position.x, ref.position.y, ref.position.z, ref.orientation.x,
                                                       ref.orientation.y, ref.orientation.z, ref.orientation.w]  # fmt: skip
        lengths = ipanema3_bundle.geometry.inverse_kinematics(np.array([p.x, p.y, p.z]), rotation_from_quaternion([q.x, q.y, q.z, q.w]))
        sample = next(s for s in samples if s.log_time == t)
        assert np.max(np.abs(lengths - sample.lengths)) < 1e-6
    for t, status in messages["/cdpr/fk_status"].items():
        ref = reference["/cdpr/fk_status"][t]
        assert status.status == ref.status == "unique" and status.certified and status.worst_cable == ref.worst_cable
        np.testing.assert_array_equal(status.position_min, ref.position_min)
        np.testing.assert_array_equal(status.cable_residuals, ref.cable_residuals)
        assert (status.header.stamp.sec, status.header.stamp.nanosec) == (ref.header.stamp.sec, ref.header.stamp.nanosec)
    # written atomically: nothing else beside it, and an existing bag is kept without --force
    assert sorted(os.listdir(tmp_path)) == ["run4", "single.mcap", "solved"]
    again = CliRunner().invoke(cli, ["solve", str(ipanema3_bundle.path), str(bag), "-o", str(out) + "/", "--no-progress"])
    assert again.exit_code == 1 and "already exists; use --force" in again.output
    assert sorted(os.listdir(tmp_path)) == ["run4", "single.mcap", "solved"]


def test_bag_output_is_ros2_only_and_an_interrupted_one_leaves_nothing(tmp_path, ipanema3_bundle, samples):
    bag = write_bag(tmp_path / "run5", ipanema3_bundle.geometry, samples)
    with pytest.raises(LogError, match="rosbag2 bag holds ROS 2"):
        solve_log(ipanema3_bundle, bag, tmp_path / "fox", format="foxglove", bag=True)

    def stop(n):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        solve_log(ipanema3_bundle, bag, tmp_path / "out", bag=True, chunk=10, progress=stop)
    assert sorted(os.listdir(tmp_path)) == ["run5"]
