"""`cdprkit simulate` on the command line: exit codes, messages, no tracebacks."""

import numpy as np
from click.testing import CliRunner

from cdprkit.cli import cli
from cdprkit.io import read_cable_lengths


def run(*args):
    result = CliRunner().invoke(cli, list(args))
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return result


def test_simulate_writes_a_readable_log(tmp_path, geometry_dir, ipanema3):
    out = tmp_path / "log.mcap"
    result = run("simulate", str(geometry_dir / "ipanema3.yaml"), "-o", str(out), "--samples", "50", "--rate", "100",
                 "--noise", "0.001", "--format", "json", "--seed", "4")  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "wrote 50 samples (100 messages, json, 100 Hz, noise 0.001 m)" in result.output and str(out) in result.output
    samples = list(read_cable_lengths(out, ipanema3))
    assert len(samples) == 50 and samples[1].log_time - samples[0].log_time == 10_000_000
    assert all(s.problem is None for s in samples) and np.all(np.isfinite([s.lengths for s in samples]))


def test_simulate_refuses_an_existing_output_without_force(tmp_path, geometry_dir):
    out = tmp_path / "log.mcap"
    out.write_bytes(b"keep me")
    args = ["simulate", str(geometry_dir / "ipanema3.yaml"), "-o", str(out), "--samples", "5"]
    result = run(*args)
    assert result.exit_code == 1 and "already exists; use --force to replace it" in result.output
    assert "Traceback" not in result.output and out.read_bytes() == b"keep me"
    result = run(*args, "--force")
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89MCAP0\r\n"


def test_simulate_usage_errors(tmp_path, geometry_dir):
    geometry = str(geometry_dir / "ipanema3.yaml")
    assert run("simulate", geometry, "-o", str(tmp_path / "a.mcap"), "--rate", "0").exit_code == 2
    assert run("simulate", geometry, "-o", str(tmp_path / "a.mcap"), "--format", "xml").exit_code == 2
    result = run("simulate", geometry, "-o", str(tmp_path / "missing" / "a.mcap"))
    assert result.exit_code == 1 and "does not exist" in result.output
    bad = run("simulate", str(tmp_path / "nope.yaml"), "-o", str(tmp_path / "a.mcap"))
    assert bad.exit_code == 1 and "cannot read file" in bad.output
    assert run("simulate", "--help").exit_code == 0
