"""The command line: exit codes, messages, no tracebacks."""

import subprocess
import sys

import pytest
import yaml
from click.testing import CliRunner

from cdprkit.cli import cli


def run(*args):
    result = CliRunner().invoke(cli, list(args))
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    return result


def test_check_accepts_every_shipped_geometry(geometry_dir):
    files = sorted(str(p) for p in geometry_dir.glob("*.yaml"))
    result = run("check", *files)
    assert result.exit_code == 0, result.output
    assert result.output.count(": ok") == len(files)
    assert "ipanema3-wek: 8 cables" in result.output
    assert result.output.count("conditioning: smallest singular value") == len(files)
    # The shared-anchor design passes; the FAST model is valid but warned about.
    assert "geometries/nist-robocrane.yaml: ok" in result.output
    assert "warning: " in result.output and "fast-telescope.yaml: " in result.output


def test_check_rejects_a_broken_file_with_one_line_per_problem(tmp_path, geometry_dir):
    data = yaml.safe_load((geometry_dir / "ipanema3.yaml").read_text())
    data["cables"][2]["anchor"] = [1.0, 2.0]
    data["workspace"]["position_min"][2] = 99.0
    broken = tmp_path / "broken.yaml"
    broken.write_text(yaml.safe_dump(data))
    result = run("check", str(broken))
    assert result.exit_code == 1
    lines = [l for l in result.output.splitlines() if l.startswith("error: ")]
    assert any("broken.yaml" in l and "cables[2].anchor" in l for l in lines)
    assert any("workspace.position_min[2]" in l for l in lines)
    assert "1 of 1 file(s) invalid" in result.output


def test_ik_prints_lengths_by_name(geometry_dir):
    result = run("ik", str(geometry_dir / "ipanema1.yaml"), "--pose", "0.1", "0.2", "1", "0", "0", "0")
    assert result.exit_code == 0, result.output
    assert "cable_1  2.588281283 m" in result.output
    assert len(result.output.splitlines()) == 8


def test_ik_with_a_bad_geometry_is_a_clean_error(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [\n")
    result = run("ik", str(bad), "--pose", "0", "0", "0", "0", "0", "0")
    assert result.exit_code == 1 and "bad.yaml" in result.output and "invalid YAML" in result.output


@pytest.mark.parametrize("command", ["check", "ik"])
def test_every_command_has_help(command):
    result = run(command, "--help")
    assert result.exit_code == 0 and len(result.output) > 100


def test_installed_entry_point_has_no_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: Bad Name\n")
    proc = subprocess.run([sys.executable, "-m", "cdprkit", "check", str(bad)], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr and "bad.yaml" in proc.stderr
