"""Benchmark (not a test): the sizing cost model (cdprkit/train/sizing.py) against measured fits.

    nice python tests/benchmarks/bench_sizing.py [--samples 40000] [--epoch-samples 60000] [--sizes 8x4,8x6]

For a few (cables, degree) sizes it runs the default pipeline's minimax polynomial fit
(`training.minimax_polynomial`, 2 Lawson reweightings, then the final evaluation pass as
`train_network` makes it) on seeded random inputs, each in a fresh child process; the numpy
network's polynomial term on as many rows (`polynomial_rows`, as the calibrate stage evaluates the
test split: in row chunks, so its memory should not grow with the rows); and one MLP epoch of `train_network` (one torch thread, as `cdprkit train --threads 1`).
It prints the wall-clock, the CPU time (all threads), the peak resident memory each added, and the
ratios estimate / measured of `polynomial_seconds`, `polynomial_bytes`, `evaluation_bytes` and
`mlp_epoch_seconds`: a ratio >= 1 means the model errs long. The measurements that calibrate
sizing.py are recorded there (MEASURED_FITS, ...). The load average is printed with them, since the
machine is shared.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

SIZES = [(8, 4), (8, 5), (6, 6), (10, 4), (12, 4), (8, 6)]
REWEIGHTINGS = 2
OUTPUTS = 12


def _peak_bytes() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0  # kB on Linux


def _one_fit(cables: int, degree: int, samples: int) -> dict:
    from cdprkit.train.training import _chunked_polynomial, minimax_polynomial

    rng = np.random.default_rng(0)
    x = rng.uniform(-1, 1, (samples, cables))
    y = np.sin(x @ rng.normal(size=(cables, OUTPUTS)))
    before = _peak_bytes()
    wall, cpu = time.perf_counter(), time.process_time()
    coeffs = minimax_polynomial(x, y, degree, REWEIGHTINGS)
    _chunked_polynomial(x, coeffs, degree)  # train_network's final pass: the polynomial's values, the MLP's base
    return {"wall": time.perf_counter() - wall, "cpu": time.process_time() - cpu, "added_bytes": _peak_bytes() - before}


def _one_evaluation(cables: int, degree: int, samples: int) -> dict:
    """Peak memory of the numpy network's polynomial term on `samples` rows, as the calibrate stage
    evaluates the test split (`NumpyNetwork.__call__` -> `polynomial_rows`)."""
    from cdprkit.fk.network import polynomial_rows
    from cdprkit.train.sizing import monomials

    x = np.random.default_rng(0).uniform(-1, 1, (samples, cables))
    weights = np.zeros((1, monomials(cables, degree), OUTPUTS))
    before = _peak_bytes()
    polynomial_rows(x, weights, degree)
    return {"added_bytes": _peak_bytes() - before}


def _one_epoch(cables: int, samples: int) -> dict:
    import torch

    from cdprkit.fk.network import NetworkSpec
    from cdprkit.train.params import default_pipeline
    from cdprkit.train.training import train_network

    torch.set_num_threads(1)
    width = int(min(128, max(32, 8 * cables)))
    params = dict(default_pipeline().params["train"], hidden=[width, width], epochs=2, early_stopping_patience=0,
                  skip_degree=1, features="lengths")
    spec = NetworkSpec(inputs=cables, points=OUTPUTS // 3, groups=1, hidden=(width, width), skip_degree=1)
    rng = np.random.default_rng(0)
    lengths = rng.uniform(1, 2, (samples, cables))
    points = np.sin(lengths @ rng.normal(size=(cables, OUTPUTS))).reshape(samples, -1, 3)
    seconds = train_network(spec, lengths, points, params, progress=False).history["seconds"]
    return {"epoch_wall": seconds[2] - seconds[1]}


def _child(args: list[str]) -> dict:
    out = subprocess.run([sys.executable, __file__, *args], check=True, capture_output=True, text=True).stdout
    return json.loads(out.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=40_000, help="fit samples per size")
    parser.add_argument("--epoch-samples", type=int, default=60_000, help="MLP epoch samples")
    parser.add_argument("--sizes", default=",".join(f"{m}x{d}" for m, d in SIZES), help="cables x degree, comma-separated")
    parser.add_argument("--epoch-cables", default="6,8,12", help="cable counts of the MLP epochs, comma-separated")
    parser.add_argument("--fit", nargs=3, type=int, help=argparse.SUPPRESS)    # child: cables degree samples
    parser.add_argument("--evaluate", nargs=3, type=int, help=argparse.SUPPRESS)  # child: cables degree samples
    parser.add_argument("--epoch", nargs=2, type=int, help=argparse.SUPPRESS)  # child: cables samples
    args = parser.parse_args()
    if args.fit:
        print(json.dumps(_one_fit(*args.fit)))
        return
    if args.evaluate:
        print(json.dumps(_one_evaluation(*args.evaluate)))
        return
    if args.epoch:
        print(json.dumps(_one_epoch(*args.epoch)))
        return

    from cdprkit.train import sizing
    from cdprkit.train.params import default_pipeline

    n = args.samples
    print(f"load average {os.getloadavg()[0]:.1f}; minimax fit ({REWEIGHTINGS} reweightings) on {n} samples")
    print("cables degree monomials | wall s  cpu s  est s  est/cpu est/wall | added GB  est GB  est/added")
    for size in args.sizes.split(","):
        m, d = (int(v) for v in size.split("x"))
        count = sizing.monomials(m, d)
        r = _child(["--fit", str(m), str(d), str(n)])
        est, est_bytes = sizing.polynomial_seconds(n, count, REWEIGHTINGS), sizing.polynomial_bytes(count)
        print(f"{m:6d} {d:6d} {count:9d} | {r['wall']:6.1f} {r['cpu']:6.1f} {est:6.1f} {est / max(r['cpu'], 1e-9):7.2f} "
              f"{est / max(r['wall'], 1e-9):8.2f} | {r['added_bytes'] / 1e9:8.2f} {est_bytes / 1e9:7.2f} "
              f"{est_bytes / max(r['added_bytes'], 1):9.2f}   (load {os.getloadavg()[0]:.1f})")
    print(f"numpy network's polynomial term on {n} rows (the calibrate stage's test split, in row chunks)")
    for size in args.sizes.split(","):
        m, d = (int(v) for v in size.split("x"))
        count = sizing.monomials(m, d)
        r = _child(["--evaluate", str(m), str(d), str(n)])
        est = sizing.evaluation_bytes(n, count)
        print(f"{m:6d} {d:6d} {count:9d} | added {r['added_bytes'] / 1e9:.2f} GB, estimated {est / 1e9:.2f} GB, "
              f"est/added {est / max(r['added_bytes'], 1):.2f}")
    train = default_pipeline().params["train"]
    print(f"MLP epoch on {args.epoch_samples} samples, one torch thread")
    for m in (int(v) for v in args.epoch_cables.split(",")):
        width = int(min(128, max(32, 8 * m)))
        r = _child(["--epoch", str(m), str(args.epoch_samples)])
        est = sizing.mlp_epoch_seconds(args.epoch_samples, m, dict(train, hidden=[width, width]), OUTPUTS)
        print(f"cables {m:2d} hidden {width}x{width}: measured {r['epoch_wall']:.2f} s, estimated {est:.2f} s, "
              f"est/measured {est / max(r['epoch_wall'], 1e-9):.2f}   (load {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
