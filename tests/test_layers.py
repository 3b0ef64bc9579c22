"""The layer rule and the install profiles: what CI refuses to let slip.

- import-linter's contracts (pyproject.toml, [tool.importlinter]) hold: no layer imports upward.
- Solving a log needs neither torch nor matplotlib, so `pip install .` (without the train extra)
  is enough to load a bundle and solve.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_import_contracts_hold(tmp_path):
    lint = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    if not Path(lint).exists():
        pytest.fail("lint-imports is missing: it comes with the test extra (import-linter)")
    # Run on the checkout's sources (the installed copy has the same modules); no cache, so a
    # stale graph can never pass a broken contract.
    proc = subprocess.run([lint, "--no-cache", "--config", str(ROOT / "pyproject.toml")],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "0 broken" in proc.stdout


def test_solving_a_log_imports_neither_torch_nor_matplotlib(ipanema3_bundle, tmp_path):
    script = textwrap.dedent(
        f"""
        import sys
        import cdprkit
        from cdprkit.apps import simulate_log, solve_log

        bundle = cdprkit.load_bundle({str(ipanema3_bundle.path)!r})
        simulate_log(bundle.geometry, {str(tmp_path / "in.mcap")!r}, samples=50, rate=100.0)
        summary = solve_log(bundle, {str(tmp_path / "in.mcap")!r}, {str(tmp_path / "out.mcap")!r})
        assert summary.samples == 50, summary
        print(" ".join(sorted(m for m in ("torch", "matplotlib") if m in sys.modules)) or "-")
        """
    )
    # Outside the checkout, so that the installed package is the one imported.
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.split()[-1] == "-", f"imported while solving: {proc.stdout.split()[-1]}"
