"""Foxglove conformance of the foxglove output, and the FkStatus message type in both formats."""

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

from cdprkit.apps import simulate_log, solve_log
from cdprkit.io import schemas

ROOT = Path(__file__).resolve().parents[1]
FOXGLOVE = {p.stem: json.loads(p.read_text()) for p in (ROOT / "tests" / "data" / "foxglove_schemas").glob("*.json")}


def messages(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        return [(schema, channel, message) for schema, channel, message in reader.iter_messages(log_time_order=False)]


@pytest.fixture(scope="module")
def solved(tmp_path_factory, ipanema3_bundle):
    """A foxglove and a ros2 solve of the same simulated log, exact lengths (noisy ones are slow today)."""
    folder = tmp_path_factory.mktemp("fox")
    log = folder / "sim.mcap"
    simulate_log(ipanema3_bundle.geometry, log, samples=300, seed=2)
    outputs = {}
    for fmt in ("foxglove", "ros2"):
        out = folder / f"out-{fmt}.mcap"
        summary = solve_log(ipanema3_bundle, log, out, format=fmt, chunk=128)
        assert summary.samples == 300
        outputs[fmt] = out
    return log, outputs


def test_every_foxglove_message_validates_against_foxglove_schemas(solved):
    _, outputs = solved
    validators = {name: jsonschema.Draft7Validator(s) for name, s in FOXGLOVE.items()}
    status = jsonschema.Draft7Validator(schemas.FK_STATUS_SCHEMA)
    seen = {}
    for schema, channel, message in messages(outputs["foxglove"]):
        assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
        value = json.loads(message.data)
        validator = validators.get(schema.name, status if schema.name == schemas.FK_STATUS else None)
        assert validator is not None, schema.name
        errors = list(validator.iter_errors(value))
        assert not errors, f"{channel.topic}: {errors[0].message} at {list(errors[0].absolute_path)}"
        # the schema embedded in the file says the same about the message
        jsonschema.validate(value, json.loads(schema.data))
        seen[schema.name] = seen.get(schema.name, 0) + 1
    assert seen["foxglove.SceneUpdate"] == seen["foxglove.PoseInFrame"] == seen["foxglove.FrameTransform"] > 0
    assert seen[schemas.FK_STATUS] == 300


def test_the_scene_draws_the_position_enclosure_as_a_translucent_box(solved):
    _, outputs = solved
    scenes, statuses = {}, {}
    for _schema, channel, message in messages(outputs["foxglove"]):
        if channel.topic == "/cdpr/scene":
            scenes[message.log_time] = json.loads(message.data)
        elif channel.topic == "/cdpr/fk_status":
            statuses[message.log_time] = json.loads(message.data)
    boxes = 0
    for t, scene in scenes.items():
        entity = {e["id"]: e for e in scene["entities"]}["enclosure"]
        status = statuses[t]
        lo, hi = status["position_min"], status["position_max"]
        if status["status"] == "unique":
            (cube,) = entity["cubes"]
            assert cube["color"]["a"] < 1  # translucent
            centre, size = cube["pose"]["position"], cube["size"]
            for i, k in enumerate("xyz"):
                assert centre[k] == pytest.approx((lo[i] + hi[i]) / 2, abs=1e-12)
                assert size[k] == pytest.approx(hi[i] - lo[i], abs=1e-12) and size[k] >= 0
            boxes += 1
    assert boxes > 0


def test_fk_status_carries_the_enclosure_and_residuals_in_both_formats(solved, ipanema3_bundle):
    log, outputs = solved
    geometry = ipanema3_bundle.geometry
    factory = DecoderFactory()
    by_format = {}
    for fmt, path in outputs.items():
        rows = {}
        for schema, channel, message in messages(path):
            if channel.topic != "/cdpr/fk_status":
                continue
            assert schema.name == "cdprkit_msgs/msg/FkStatus"
            if fmt == "foxglove":
                rows[message.log_time] = json.loads(message.data)
            else:
                assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
                msg = factory.decoder_for("cdr", schema)(message.data)
                rows[message.log_time] = {name: getattr(msg, name) for name, _ in schemas.FK_STATUS_FIELDS}
                rows[message.log_time]["header"] = {"frame_id": msg.header.frame_id,
                                                    "stamp": {"sec": msg.header.stamp.sec, "nanosec": msg.header.stamp.nanosec}}
        by_format[fmt] = rows
    assert by_format["ros2"].keys() == by_format["foxglove"].keys() and len(by_format["ros2"]) == 300
    poses = {}
    for _schema, channel, message in messages(outputs["foxglove"]):
        if channel.topic == "/cdpr/platform_pose":
            poses[message.log_time] = json.loads(message.data)["pose"]["position"]
    for t, fox in by_format["foxglove"].items():
        ros = by_format["ros2"][t]
        for name, kind in schemas.FK_STATUS_FIELDS:
            if name == "solve_time_us":  # two runs: two timings
                continue
            a, b = fox[name], ros[name]
            if kind.startswith("f8"):  # JSON null is NaN in CDR
                a = np.array(a, dtype=float)
                np.testing.assert_array_equal(a, np.array(b, dtype=float))
            else:
                assert a == b, name
        assert fox["header"] == ros["header"] and fox["header"]["frame_id"] == geometry.frame
        assert fox["status"] == "unique" and fox["certified"] and fox["has_pose"] and fox["method"] == "certified"
        assert fox["tolerance"] == geometry.cable_length_tolerance and fox["boxes"] >= 1 and fox["iterations"] == -1
        position = [poses[t][k] for k in "xyz"]
        assert all(lo <= p <= hi for lo, p, hi in zip(fox["position_min"], position, fox["position_max"]))
        residuals = np.array(fox["cable_residuals"])
        assert residuals.shape == (geometry.num_cables,) and np.all(residuals >= 0)
        assert fox["max_cable_residual"] == pytest.approx(residuals.max(), rel=1e-6, abs=1e-12)
        assert fox["worst_cable"] == geometry.cable_names[int(np.argmax(residuals))]


def test_the_shipped_ros2_interface_package_defines_what_the_logs_hold():
    shipped = (ROOT / "ros2" / "cdprkit_msgs" / "msg" / "FkStatus.msg").read_text()
    assert shipped == schemas.FK_STATUS_MSG
    fields = schemas.msg_fields(shipped)
    assert fields[0] == ("std_msgs/Header", "header")
    names = [n for _, n in fields]
    for required in ("status", "certified", "tolerance", "position_min", "position_max", "rotation_max_angle_deg",
                     "max_cable_residual", "cable_residuals", "worst_cable", "boxes", "solve_time_us", "method", "injective"):
        assert required in names
    # rosbags (an independent parser) reads the definition embedded in the logs
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    types = get_types_from_msg(schemas.ROS2_MSGDEFS[schemas.FK_STATUS].split("=" * 80)[0], schemas.FK_STATUS)
    typestore.register(types)
    assert [f[0] for f in typestore.get_msgdef(schemas.FK_STATUS).fields] == names
