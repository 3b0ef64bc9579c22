"""Every script in tests/benchmarks/ runs to its end with tiny sizes (a smoke run: the scripts that
produce the figures in docs/ must not break unnoticed). Nothing is timed here."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BENCHMARKS = ROOT / "tests" / "benchmarks"


def run(script, *args, timeout=240):
    done = subprocess.run([sys.executable, str(BENCHMARKS / script), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)
    assert done.returncode == 0, f"{script} failed:\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    return done.stdout


def test_every_benchmark_script_has_a_smoke_run():
    scripts = sorted(p.name for p in BENCHMARKS.glob("bench_*.py"))
    assert scripts and set(scripts) <= set(SMOKE), f"no smoke run for {sorted(set(scripts) - set(SMOKE))}"


def smoke_interval(_bundle, _tmp):
    out = run("bench_interval.py", "--poses", 2, "--size", 0.5, 0.5, 0.5, "--angle", 2)
    assert "boxes     avg" in out


def smoke_tolerance(_bundle, _tmp):
    out = run("bench_tolerance.py", "--poses", 2, "--edge-poses", 1, "--max-time", 0.05)
    assert out.count("| edge ε") == 36 and "| local ±2 cm" in out


def smoke_log_io(_bundle, _tmp):
    run("bench_log_io.py", "--samples", 200, "--chunk", 100, "--repeat", 1)


def smoke_solve_log(bundle, tmp):
    run("bench_solve_log.py", "--samples", 200, "--bundle", bundle.path, "--threads", 1, "--chunk", 100, "--keep", tmp)


def smoke_latency(bundle, _tmp):
    run("bench_latency.py", bundle.path, "--poses", 20)


def smoke_tracker(bundle, _tmp):
    run("bench_tracker.py", bundle.path, "--seconds", 0.05, "--repeat", 2)  # every log kind, the repeat check


def smoke_cpp(bundle, tmp):
    run("bench_cpp.py", bundle.path, "--seconds", 0.02, "--build", tmp / "build", timeout=600)


def smoke_noisy(bundle, _tmp):
    run("bench_noisy.py", "--bundle", bundle.path, "--samples", 200, "--threads", 1, "--tight", 2)


def smoke_designs(bundle, tmp):
    """One design, reusing the session's quick bundle (retrain finds it up to date)."""
    geometries, bundles = tmp / "geometries", tmp / "zoo"
    geometries.mkdir()
    shutil.copy(ROOT / "geometries" / "ipanema3.yaml", geometries)
    shutil.copytree(bundle.path, bundles / Path(bundle.path).name)
    out = run("bench_designs.py", "--bundles", bundles, "--geometries", geometries, "--pipeline",
              ROOT / "pipelines" / "quick.yaml", "--poses", 5)
    assert "goals met on" in out and "the fastest of 3 runs" in out
    out = run("bench_designs.py", "--bundles", bundles, "--no-retrain", "--poses", 3, "--repeat", 1)
    assert "| ipanema3-wek | 8 |" in out and "pipeline: quick" in out


def smoke_box_width(bundle, _tmp):
    out = run("bench_box_width.py", bundle.path, "--poses", 3, "--widths", 1, 30)
    assert out.count("half-width") == 2 and "unique 3/3" in out


def smoke_sizing(_bundle, _tmp):
    out = run("bench_sizing.py", "--samples", 1000, "--sizes", "6x2", "--epoch-samples", 1000, "--epoch-cables", 6)
    assert out.count("est/added") == 2 and "est/measured" in out


def smoke_proof_steps(bundle, _tmp):
    if not (shutil.which("g++") or shutil.which("c++")):
        pytest.skip("no C++ compiler")
    out = run("bench_proof_steps.py", bundle.path, "--poses", 5, "--passes", 1, "--rounds", 1, timeout=600)
    assert "solve_interval (whole)" in out and "Krawczyk test on the box" in out


SMOKE = {
    "bench_box_width.py": smoke_box_width,
    "bench_cpp.py": smoke_cpp,
    "bench_designs.py": smoke_designs,
    "bench_interval.py": smoke_interval,
    "bench_latency.py": smoke_latency,
    "bench_log_io.py": smoke_log_io,
    "bench_noisy.py": smoke_noisy,
    "bench_proof_steps.py": smoke_proof_steps,
    "bench_sizing.py": smoke_sizing,
    "bench_solve_log.py": smoke_solve_log,
    "bench_tolerance.py": smoke_tolerance,
    "bench_tracker.py": smoke_tracker,
}


@pytest.mark.parametrize("script", sorted(SMOKE))
def test_benchmark_smoke_run(script, ipanema3_bundle, tmp_path):
    if not (BENCHMARKS / script).is_file():
        pytest.skip(f"{script} is not in this checkout")
    SMOKE[script](ipanema3_bundle, tmp_path)
