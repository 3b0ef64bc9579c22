"""A whole `solve_log` foxglove run (JSON input, reader + pipeline + writer) against a digest of
its messages: any change to what is written fails here. (Regenerated when /cdpr/fk_status became
the FkStatus message type and the scene gained the enclosure box; docs/logs.md.)

The solver is a stub (a fixed function of the lengths), so the digest depends on cdprkit/logs
alone, not on the trained network or the interval solver. If the output is changed on purpose,
regenerate DIGEST (`python tests/test_solve_log_golden.py DIR` prints it) and say why in the commit.
"""

import hashlib
import json
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import Writer

from cdprkit.apps import solve_log
from cdprkit.fk.results import Results
from cdprkit.io.schemas import JOINT_STATE
from cdprkit.model.rotations import rotation_xyz

DIGEST = "86789f29bb2aa695edb86c25108498003a0f226d625aca276950ba96aa2b5fa6"
N = 2500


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


def write_input(path, geometry):
    """N JSON joint states (json.dumps' default separators), with a bad message every so often."""
    rng = np.random.default_rng(11)
    names = list(geometry.cable_names)
    with open(path, "wb") as f:
        writer = Writer(f, chunk_size=200_000)
        writer.start()
        channel = writer.register_channel("/cdpr/joint_states", "json", writer.register_schema(JOINT_STATE, "jsonschema", b"{}"))
        for i in range(N):
            position = rng.uniform(5.0, 10.0, len(names)).tolist()
            n = list(names)
            if i % 97 == 5:
                position[2] = None  # NaN
            elif i % 89 == 7:
                position[4] = -1.0
            elif i % 101 == 9:
                n, position = n[:2] + n[3:], position[:2] + position[3:]
            elif i % 13 == 0:
                position[i % 8] = round(position[i % 8], 2)  # a short number
            stamp = {"sec": 1_704_067_200 + i // 1000, "nanosec": (i % 1000) * 1_000_000}
            data = json.dumps({"header": {"stamp": stamp, "frame_id": ""}, "name": n, "position": position}).encode()
            if i % 211 == 17:
                data = b'{"name": [broken'
            t = 1_704_067_200 * 10**9 + i * 1_000_000
            writer.add_message(channel, t, data, t)
        writer.finish()


def messages_digest(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            h.update(channel.topic.encode() + b"\0" + struct.pack("<QQI", message.log_time, message.publish_time, len(message.data)))
            h.update(message.data)
    return h.hexdigest()


def golden_digest(folder) -> str:
    from cdprkit import Geometry

    geometry = Geometry.from_yaml(Path(__file__).resolve().parent.parent / "geometries" / "ipanema3.yaml")
    log, out = Path(folder) / "in.mcap", Path(folder) / "out.mcap"
    write_input(log, geometry)
    summary = solve_log(StubBundle(geometry), log, out, chunk=700, tracking=False)
    assert summary.format == "foxglove" and summary.samples == N and 0 < summary.poses < N
    return messages_digest(out)


def test_solve_log_foxglove_output_is_unchanged(tmp_path):
    # In a fresh interpreter: earlier tests (codac's import) leave this process's numpy computing
    # the stub's numbers with other roundings, which would change them (not how they are written).
    run = subprocess.run([sys.executable, __file__, str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == DIGEST


if __name__ == "__main__":
    print(golden_digest(sys.argv[1]))
