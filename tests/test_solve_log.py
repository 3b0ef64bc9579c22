"""`cdprkit solve` / `solve_log`: simulate -> solve -> read back by independent decoders; damaged
inputs, bad samples, refused outputs. One quick-pipeline bundle is trained per session (~10 s)."""

import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer

from cdprkit.bundle import load_bundle
from cdprkit.cli import cli
from cdprkit.errors import LogError
from cdprkit.io import read_cable_lengths
from cdprkit.apps import simulate_log, solve_log
from cdprkit.io.schemas import FK_STATUS, FK_STATUS_FIELDS, JOINT_STATE, ROS2_MSGDEFS
from cdprkit.model.rotations import rotation_from_quaternion

ROOT = Path(__file__).resolve().parent.parent
GEOMETRIES = ROOT / "geometries"

N = 40


@pytest.fixture(scope="session")
def bundle_dir(tmp_path_factory):
    from cdprkit.train import train_bundle

    folder = tmp_path_factory.mktemp("bundle")
    train_bundle(GEOMETRIES / "ipanema3.yaml", ROOT / "pipelines" / "quick.yaml", folder / "ipanema3", folder / ".cache",
                 progress=False, threads=1)  # fmt: skip
    return folder / "ipanema3"


@pytest.fixture(scope="session")
def bundle(bundle_dir):
    return load_bundle(bundle_dir)


def run(*args):
    result = CliRunner().invoke(cli, [str(a) for a in args])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return result


def decoded(path):
    """Every message as (topic, schema name, log_time, value), by mcap's reader and mcap_ros2 alone."""
    factory = DecoderFactory()
    with open(path, "rb") as f:
        out = []
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
            if channel.message_encoding == "json":
                value = json.loads(message.data)
            else:
                value = factory.decoder_for(channel.message_encoding, schema)(message.data)
                if schema.name == FK_STATUS:  # fields by name, as the JSON of the foxglove format has them
                    stamp = {"sec": value.header.stamp.sec, "nanosec": value.header.stamp.nanosec}
                    value = {"header": {"stamp": stamp, "frame_id": value.header.frame_id},
                             **{name: getattr(value, name) for name, _ in FK_STATUS_FIELDS}}
            out.append((channel.topic, schema.name, message.log_time, value))
        return out


def pose_of(value, fmt):
    """(position, quaternion xyzw) of a PoseStamped (decoded CDR) or a foxglove.PoseInFrame (JSON)."""
    if fmt == "ros2":
        p, q = value.pose.position, value.pose.orientation
        return np.array([p.x, p.y, p.z]), np.array([q.x, q.y, q.z, q.w])
    p, q = value["pose"]["position"], value["pose"]["orientation"]
    return np.array([p["x"], p["y"], p["z"]]), np.array([q["x"], q["y"], q["z"], q["w"]])


def by_topic(messages, topic):
    return {t: v for top, _s, t, v in messages if top == topic}


def assert_same_pose(got, want, fmt_got, fmt_want, tol=1e-6):
    (p, q), (p0, q0) = pose_of(got, fmt_got), pose_of(want, fmt_want)
    assert np.max(np.abs(p - p0)) < tol
    R, R0 = rotation_from_quaternion(q), rotation_from_quaternion(q0)
    assert np.max(np.abs(R - R0)) < tol


@pytest.mark.parametrize("sim_format, out_format", [("ros2", "ros2"), ("json", "foxglove")])
def test_round_trip_recovers_the_true_poses(tmp_path, bundle_dir, sim_format, out_format):
    log = tmp_path / "log.mcap"
    simulate_log(load_bundle(bundle_dir).geometry, log, samples=N, rate=1000.0, format=sim_format, seed=2)
    out = tmp_path / "poses.mcap"
    result = run("solve", bundle_dir, log, "-o", out, "--no-progress")  # format: the input's default
    assert result.exit_code == 0, result.output
    assert f"solved {N} samples" in result.output and f"unique {N}" in result.output and str(out) in result.output
    assert "samples/s" in result.output
    messages = decoded(out)
    truth = by_topic(decoded(log), "/cdpr/true_pose")
    poses, statuses, tf = (by_topic(messages, t) for t in ("/cdpr/platform_pose", "/cdpr/fk_status", "/tf"))
    assert sorted(poses) == sorted(truth) == sorted(statuses) == sorted(tf) and len(poses) == N
    schema_names = {s for top, s, _t, _v in messages if top == "/cdpr/platform_pose"}
    assert schema_names == ({"geometry_msgs/msg/PoseStamped"} if out_format == "ros2" else {"foxglove.PoseInFrame"})
    assert (out_format == "foxglove") == any(top == "/cdpr/scene" for top, *_ in messages)
    for t, want in truth.items():
        assert_same_pose(poses[t], want, out_format, sim_format)
        status = statuses[t]
        assert status["status"] == "unique" and status["method"] == "certified" and status["boxes"] >= 1
        assert status["max_cable_residual"] < 1e-6 and status["solve_time_us"] > 0 and status["enclosure_width"] > 0
        sec, nanosec = divmod(t, 10**9)
        assert status["header"]["stamp"] == {"sec": sec, "nanosec": nanosec}


def test_tracking_starts_odd_samples_from_their_neighbours(tmp_path, bundle):
    log = tmp_path / "log.mcap"
    simulate_log(bundle.geometry, log, samples=21, format="ros2", seed=1)
    tracked = solve_log(bundle, log, tmp_path / "a.mcap", chunk=8)
    plain = solve_log(bundle, log, tmp_path / "b.mcap", chunk=8, tracking=False)
    assert tracked.counts == plain.counts == {"unique": 21}
    assert tracked.tracked == 10 and plain.tracked == 0  # chunks of 8, 8, 5: 4 + 4 + 2 odd samples
    a, b = (by_topic(decoded(tmp_path / n), "/cdpr/platform_pose") for n in ("a.mcap", "b.mcap"))
    for t in a:
        assert_same_pose(a[t], b[t], "ros2", "ros2", tol=1e-8)
    starts = [v["start"] for v in by_topic(decoded(tmp_path / "a.mcap"), "/cdpr/fk_status").values()]
    assert starts.count("neighbours") == 10


def write_joint_states(path, geometry, rows, chunk_size=1 << 20):
    """A ROS 2 log written by mcap-ros2-support; rows are (names, positions)."""
    with Ros2Writer(str(path), chunk_size=chunk_size) as writer:
        schema = writer.register_msgdef(JOINT_STATE, ROS2_MSGDEFS[JOINT_STATE])
        for i, (names, position) in enumerate(rows):
            msg = {"header": {"stamp": {"sec": 7, "nanosec": i}, "frame_id": ""}, "name": list(names),
                   "position": list(position), "velocity": [], "effort": []}  # fmt: skip
            writer.write_message("/cdpr/joint_states", schema, msg, log_time=1000 + i)
    return path


def test_bad_samples_get_a_status_and_no_pose_and_the_others_go_on(tmp_path, bundle_dir, bundle):
    g = bundle.geometry
    names = list(g.cable_names)
    centre = 0.5 * (g.workspace.position_min + g.workspace.position_max)
    good = g.inverse_kinematics(centre[None], np.eye(3)[None])[0].tolist()
    nan = good[:2] + [math.nan] + good[3:]
    negative = good[:4] + [-1.0] + good[5:]
    far = [100.0] * len(good)  # no pose in the workspace has these lengths
    rows = [(names, good), (names, nan), (names[:2] + names[3:], good[:2] + good[3:]), (names, negative), (names, far),
            (names, good)]  # fmt: skip
    log = write_joint_states(tmp_path / "bad.mcap", g, rows)
    out = tmp_path / "out.mcap"
    result = run("solve", bundle_dir, log, "-o", out, "--no-progress")
    assert result.exit_code == 0, result.output
    messages = decoded(out)
    poses, statuses = by_topic(messages, "/cdpr/platform_pose"), by_topic(messages, "/cdpr/fk_status")
    assert sorted(statuses) == [1000 + i for i in range(6)] and sorted(poses) == [1000, 1005]
    s = [statuses[1000 + i] for i in range(6)]
    assert [x["status"] for x in s] == ["unique", "invalid_input", "invalid_input", "invalid_input", "none", "unique"]
    assert s[1]["message"] == "invalid cable length(s): cable_3 = nan"
    assert s[2]["message"] == "missing cable(s) cable_3"
    assert s[3]["message"] == "invalid cable length(s): cable_5 = -1 < 0"
    assert s[4]["message"] and math.isnan(s[4]["max_cable_residual"]) and not s[4]["has_pose"]
    for x in s[1:4]:  # unreadable: not solved, so the numbers are NaN and -1
        assert x["boxes"] == -1 and math.isnan(x["solve_time_us"]) and np.isnan(x["cable_residuals"]).all()
        assert x["start"] == "" and x["worst_cable"] == "" and not x["certified"]
    assert s[0]["message"] == "" and s[5]["start"] in ("network", "neighbours") and s[0]["certified"] and s[0]["boxes"] >= 1
    assert s[0]["worst_cable"] in g.cable_names and len(s[0]["cable_residuals"]) == g.num_cables
    for t in (1000, 1005):
        p, q = pose_of(poses[t], "ros2")
        assert np.max(np.abs(p - centre)) < 1e-6 and np.max(np.abs(rotation_from_quaternion(q) - np.eye(3))) < 1e-6
    assert "unique 2" in result.output and "invalid_input 3" in result.output and "none 1" in result.output


@pytest.mark.parametrize("fraction", [0.5, 0.999])
def test_a_truncated_input_is_solved_as_far_as_it_reads_then_exit_1(tmp_path, bundle_dir, bundle, fraction):
    sim = tmp_path / "sim.mcap"
    simulate_log(bundle.geometry, sim, samples=60, seed=4)
    samples = list(read_cable_lengths(sim, bundle.geometry))
    truth = by_topic(decoded(sim), "/cdpr/true_pose")
    # small chunks, so that a cut leaves whole chunks behind
    full = write_joint_states(tmp_path / "full.mcap", bundle.geometry,
                              [(bundle.geometry.cable_names, s.lengths.tolist()) for s in samples], chunk_size=1024)  # fmt: skip
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * fraction)])
    out = tmp_path / "out.mcap"
    result = run("solve", bundle_dir, cut, "-o", out, "--no-progress")
    assert result.exit_code == 1, result.output
    assert "damaged:" in result.output and "messages on /cdpr/joint_states were read" in result.output
    read = int(re.search(r"\n(\d+) messages on /cdpr/joint_states were read", result.output).group(1))
    assert 0 < read <= 60 and (read == 60 if fraction > 0.99 else read < 60)
    assert f"the {read} samples read were solved and written to {out}" in result.output
    messages = decoded(out)
    poses, statuses = by_topic(messages, "/cdpr/platform_pose"), by_topic(messages, "/cdpr/fk_status")
    assert len(statuses) == len(poses) == read and all(v["status"] == "unique" for v in statuses.values())
    times = sorted(truth)[:read]
    for t, i in zip(times, range(read)):  # the rewritten log's times are 1000 + i
        assert_same_pose(poses[1000 + i], truth[t], "ros2", "ros2")


def test_existing_output_refused_without_force_and_input_never_overwritten(tmp_path, bundle_dir, bundle):
    log = tmp_path / "log.mcap"
    simulate_log(bundle.geometry, log, samples=3, format="json")
    out = tmp_path / "out.mcap"
    out.write_bytes(b"keep me")
    result = run("solve", bundle_dir, log, "-o", out)
    assert result.exit_code == 1 and "already exists; use --force to replace it" in result.output
    assert out.read_bytes() == b"keep me" and "Traceback" not in result.output
    before = log.read_bytes()
    same = run("solve", bundle_dir, log, "-o", log, "--force")
    assert same.exit_code == 1 and "the output is the input log" in same.output and log.read_bytes() == before
    result = run("solve", bundle_dir, log, "-o", out, "--force", "--format", "ros2")  # with the progress bar
    assert result.exit_code == 0, result.output
    assert {s for top, s, *_ in decoded(out) if top == "/cdpr/platform_pose"} == {"geometry_msgs/msg/PoseStamped"}
    assert sorted(os.listdir(tmp_path)) == ["log.mcap", "out.mcap"]  # no temporary file left


def test_an_interrupted_run_leaves_no_output(tmp_path, bundle):
    log = tmp_path / "log.mcap"
    simulate_log(bundle.geometry, log, samples=6)

    def interrupt(n):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        solve_log(bundle, log, tmp_path / "out.mcap", chunk=2, progress=interrupt)
    assert sorted(os.listdir(tmp_path)) == ["log.mcap"]


def test_log_of_another_robot_and_usage_errors(tmp_path, bundle_dir, bundle):
    names = [f"w{i}" for i in range(8)]
    log = write_joint_states(tmp_path / "other.mcap", bundle.geometry, [(names, [5.0] * 8)] * 2)
    result = run("solve", bundle_dir, log, "-o", tmp_path / "out.mcap")
    assert result.exit_code == 1 and "do not match geometry" in result.output
    assert not (tmp_path / "out.mcap").exists() and sorted(os.listdir(tmp_path)) == ["other.mcap"]
    assert run("solve", bundle_dir, log, "-o", tmp_path / "o.mcap", "--topic", "/nope").exit_code == 1
    assert run("solve", bundle_dir, log, "-o", tmp_path / "o.mcap", "--method", "magic").exit_code == 2
    assert run("solve", tmp_path / "no-bundle", log, "-o", tmp_path / "o.mcap").exit_code == 1
    with pytest.raises(LogError, match="unknown method"):
        solve_log(bundle, log, tmp_path / "o.mcap", method="magic")


def test_help_text():
    result = run("solve", "--help")
    assert result.exit_code == 0
    for word in ("BUNDLE INPUT", "--output", "--method", "--topic", "--format", "--tolerance", "--force", "/cdpr/fk_status"):
        assert word in result.output
    assert "solve" in run("--help").output


def test_sigterm_removes_the_partial_output(tmp_path, bundle_dir, bundle, monkeypatch):
    import signal

    import cdprkit.apps

    log = tmp_path / "log.mcap"
    simulate_log(bundle.geometry, log, samples=6)
    real = cdprkit.apps.solve_log

    def terminated_midway(*args, **kwargs):
        kwargs["chunk"], kwargs["progress"] = 2, lambda n: os.kill(os.getpid(), signal.SIGTERM)
        return real(*args, **kwargs)

    monkeypatch.setattr(cdprkit.apps, "solve_log", terminated_midway)
    before = signal.getsignal(signal.SIGTERM)
    result = CliRunner().invoke(cli, ["solve", str(bundle_dir), str(log), "-o", str(tmp_path / "out.mcap")])
    assert result.exit_code == 128 + signal.SIGTERM
    assert sorted(os.listdir(tmp_path)) == ["log.mcap"] and signal.getsignal(signal.SIGTERM) == before


def test_time_limit_per_sample_makes_hard_samples_undecided(tmp_path, bundle_dir, bundle):
    log = tmp_path / "noisy.mcap"
    simulate_log(bundle.geometry, log, samples=4, noise=1e-3, seed=3)  # inconsistent lengths, tolerance 0
    result = run("solve", bundle_dir, log, "-o", tmp_path / "out.mcap", "--max-time", "0.01", "--no-progress")
    assert result.exit_code == 0, result.output
    statuses = by_topic(decoded(tmp_path / "out.mcap"), "/cdpr/fk_status").values()
    assert len(statuses) == 4 and all(s["status"] in ("undecided", "none") for s in statuses)
    assert all(s["solve_time_us"] < 2e6 for s in statuses)


def test_the_progress_callbacks_get_the_message_count_and_every_chunk(tmp_path, bundle):
    """What the CLI's progress bar is fed: the total from the log's summary (so it can show an
    ETA), then each chunk's size; a truncated log has no summary, so no total."""
    log = tmp_path / "log.mcap"
    simulate_log(bundle.geometry, log, samples=21, format="ros2", seed=2)
    totals, chunks = [], []
    solve_log(bundle, log, tmp_path / "out.mcap", chunk=8, progress=chunks.append, expect=totals.append)
    assert totals == [21] and chunks == [8, 8, 5]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(log.read_bytes()[:-200])  # the summary section is gone
    totals.clear()
    solve_log(bundle, cut, tmp_path / "cut-out.mcap", expect=totals.append)
    assert totals == [None]
