"""Pipeline fields set to `auto`, chosen from the design and a training-time budget.

The costs are a model of the work, not a measurement: a least-squares pass over N samples with M
monomials costs about N (2 M² / FLOPS + M · MONOMIAL_S), and an MLP epoch about N · 6 · parameters /
TORCH_FLOPS. The rates come from `tests/benchmarks/bench_sizing.py` (the fit and an epoch timed at
several sizes on this project's 2-core machine, CPU time of all threads) and are set so that every
estimate there is at least 1.3 times the measured CPU time, so estimates err long but not by much
(the earlier rates, taken as wall-clock under load, overestimated 2.7-3.9 times and kept 8-cable
designs from a degree-6 fit that runs in about 4 minutes). The choice is deterministic (no timing
at run time), so a design and a pipeline always resolve to the same values and the same cache keys.

Rules, in order:
- features (`train.features: auto`): squared lengths or plain lengths, whichever gives the smaller
  held-out maximum in a pilot: a degree-2 least-squares polynomial on PILOT_TRAIN seeded poses,
  checked on PILOT_TEST others (a second or two). Squared lengths win on fully constrained robots
  (nearly linear in the positions); on suspended ones (all anchors in one plane: CaRoCa, CoGiRo,
  NIST, FAST) plain lengths do (CaRoCa, degree 5 on 60,000 poses: 89 mm with squares, 18 mm without);
- polynomial (`train.skip_degree: auto`): the highest degree whose monomial count stays within
  MAX_MONOMIALS and the memory budget, and for which the polynomial's share of the budget affords at
  least SAMPLES_PER_MONOMIAL training samples per monomial (fewer would over-fit the maximum error);
- training samples (`sample.train: auto`): as many as that share affords, at most MAX_SAMPLES
  (beyond it the test maximum stopped improving on the designs we measured);
- test samples (`sample.test: auto`): 30 % of the training samples, within [4,000, 60,000] (the
  calibrate stage evaluates them in row chunks, so their number does not raise the peak memory:
  `evaluation_bytes` stays below the fit's `polynomial_bytes`);
- MLP (`train.hidden: auto`): two layers of 8 per cable, within [32, 128];
- epochs (`train.epochs: auto`): what the MLP's share of the budget affords, within [3, 30];
  early stopping ends the MLP phase where it stops lowering the validation maximum, so the
  budget goes to the MLP only on designs where it helps.
"""

from __future__ import annotations

import copy
from dataclasses import replace
from math import comb

import numpy as np

from ..fk.network import EVALUATION_CHUNK, monomial_matrix
from ..model.geometry import Geometry
from ..model.reference_points import choose_reference_points
from . import stages as st
from .params import AUTO, Pipeline

# What tests/benchmarks/bench_sizing.py measured on this machine (niced, load average 9-15), which the
# rates below are calibrated on; tests/test_designs.py keeps every estimate within [TIME_MARGIN, 2] times
# its measurement (memory: [1, 1.2]; it does not vary with the load). Fits: (cables, degree, samples,
# CPU seconds of all threads, peak resident bytes the fit added), 2 reweightings and the final pass, with
# the design matrices in reused buffers (training.least_squares_polynomial). Before the buffers, at load
# 3-7: 6.2 / 9.2 / 9.7 / 14.9 / 23.4 / 58.1 s and 0.54 / 0.89 / 0.92 / 1.19 / 1.67 / 2.75 GB.
MEASURED_FITS = (
    (8, 4, 40_000, 4.6, 0.21e9),
    (6, 6, 40_000, 9.1, 0.39e9),
    (10, 4, 40_000, 10.0, 0.42e9),
    (8, 5, 40_000, 14.5, 0.53e9),
    (12, 4, 40_000, 26.9, 0.76e9),
    (8, 6, 40_000, 51.5, 1.26e9),
)
# The numpy network's polynomial term evaluated on 40,000 rows as the calibrate stage evaluates the test split
# (in EVALUATION_CHUNK-row pieces): (cables, degree, rows, peak resident bytes it added; the larger of two
# runs, which differed by up to 40 %: OpenBLAS's work buffers). In one piece it was 3.3 GB at 8 x 6.
MEASURED_EVALUATIONS = ((8, 6, 40_000, 0.18e9), (8, 5, 40_000, 0.09e9), (12, 4, 40_000, 0.12e9), (6, 6, 40_000, 0.07e9),
                        (8, 4, 40_000, 0.04e9), (10, 4, 40_000, 0.07e9))
# Epochs: (inputs, hidden width, samples (5 % held out), seconds of one epoch, one torch thread; the larger of two runs).
MEASURED_EPOCHS = ((6, 48, 60_000, 0.24), (8, 64, 60_000, 0.25), (12, 96, 60_000, 0.29))
TIME_MARGIN = 1.3           # estimates err long by at least this (the load varies)
FLOPS = 60e9                # dense float64 Gram products, numpy's BLAS on 2 cores (CPU time of both)
MONOMIAL_S = 6e-8           # building / evaluating one monomial of one sample, seconds
TORCH_FLOPS = 3e9           # small MLPs: per-batch overhead dominates, so the estimate errs long on wide ones
POLYNOMIAL_SHARE = 0.6      # of the budget; the rest goes to the MLP
SAMPLES_PER_MONOMIAL = 30
MAX_SAMPLES = 200_000
MIN_SAMPLES = 5_000
MAX_MONOMIALS = 6000        # as stages.MAX_MONOMIALS: beyond it memory and time outgrow the gain
MAX_DEGREE = 6
CHUNK = 20_000              # rows per least-squares chunk (training.least_squares_polynomial)
# The fit's peak: about 2.4 chunk-sized arrays, the Gram matrix and a little more (MEASURED_FITS); these err
# long by 4-15 %. (Fresh arrays for every level and the weighted copy held about 5.3 chunk-sized arrays.)
CHUNK_COPIES = 2.5
FIT_OVERHEAD_BYTES = 0.04e9
# The evaluation's peak: about 1.7 chunk x monomial arrays and BLAS buffers (MEASURED_EVALUATIONS); this errs
# long by 4-15 %.
EVALUATION_COPIES = 1.9
EVALUATION_OVERHEAD_BYTES = 0.015e9
PILOT_TRAIN, PILOT_TEST, PILOT_DEGREE = 6000, 3000, 2


def monomials(inputs: int, degree: int) -> int:
    return comb(inputs + degree, degree)


def polynomial_seconds(samples: int, count: int, reweightings: int) -> float:
    """Estimated time of the minimax fit: (1 + r) least-squares passes, r residual passes, 1 final pass."""
    fit = 2.0 * count * count / FLOPS + count * MONOMIAL_S
    return samples * ((1 + reweightings) * fit + (reweightings + 1) * count * MONOMIAL_S)


def polynomial_bytes(count: int) -> float:
    """Peak memory the chunked fit adds: about CHUNK_COPIES chunk-sized arrays at once (the design-matrix
    buffer and its weighted copy, and a row block of the build's temporaries), the Gram matrix, and
    FIT_OVERHEAD_BYTES (BLAS buffers, per-sample residuals)."""
    return 8.0 * (CHUNK_COPIES * CHUNK * count + count * count) + FIT_OVERHEAD_BYTES


def evaluation_bytes(rows: int, count: int) -> float:
    """Peak memory of the numpy network's polynomial term on `rows` rows (`fk.network.polynomial_rows`:
    EVALUATION_CHUNK rows at a time): what the calibrate stage adds when it evaluates the test split.
    Bounded by the chunk, so below the fit's `polynomial_bytes` for any number of rows."""
    return 8.0 * EVALUATION_COPIES * min(rows, EVALUATION_CHUNK) * count + EVALUATION_OVERHEAD_BYTES


def mlp_parameters(inputs: int, hidden: list[int], outputs: int) -> int:
    widths = [inputs, *hidden, outputs]
    return sum(a * b + b for a, b in zip(widths[:-1], widths[1:]))


def mlp_epoch_seconds(samples: int, inputs: int, train: dict, outputs: int) -> float:
    """Estimated time of one MLP epoch over the fitted (not held-out) part of the training samples."""
    fitted = samples * (1 - train["validation_fraction"])
    return fitted * 6 * mlp_parameters(inputs, train["hidden"], outputs) / TORCH_FLOPS


def pilot_errors(geometry: Geometry, sample_params: dict) -> dict[str, float]:
    """Held-out maximum error (metres) of a degree-2 polynomial in each kind of input feature."""
    params = dict(sample_params, train=PILOT_TRAIN, test=PILOT_TEST)
    samples = st.sample(geometry, params)
    reference = choose_reference_points(geometry)
    fit_y = st.targets(reference, samples, "train").reshape(PILOT_TRAIN, -1)
    test_y = st.targets(reference, samples, "test").reshape(PILOT_TEST, -1)
    out = {}
    for kind in ("squared", "lengths"):
        fit_x, test_x = (samples[f"{split}_lengths"] ** (2 if kind == "squared" else 1) for split in ("train", "test"))
        low, span = fit_x.min(axis=0), np.maximum(np.ptp(fit_x, axis=0), 1e-300)
        design = monomial_matrix(2 * (fit_x - low) / span - 1, PILOT_DEGREE)
        coeffs = np.linalg.lstsq(design, fit_y, rcond=None)[0]
        predicted = monomial_matrix(2 * (test_x - low) / span - 1, PILOT_DEGREE) @ coeffs
        out[kind] = float(np.max(np.abs(predicted - test_y)))
    return out


def size_pipeline(geometry: Geometry, pipeline: Pipeline, outputs: int) -> tuple[Pipeline, list[str]]:
    """The pipeline with every `auto` field resolved, and one line per choice saying why.

    `outputs` is the number of network outputs (3 per reference point).
    """
    params = copy.deepcopy(pipeline.params)
    sample, train, budget = params["sample"], params["train"], params["sizing"]
    m = geometry.num_cables
    seconds = budget["training_seconds"]
    memory = budget["memory_gb"] * 1e9
    reasons: list[str] = []
    if not any(v == AUTO for section in (sample, train) for v in section.values()):
        return pipeline, reasons
    if train["features"] == AUTO:
        errors = pilot_errors(geometry, sample)
        train["features"] = min(errors, key=errors.get)
        reasons.append(f"train.features = {train['features']}: pilot degree-{PILOT_DEGREE} fit, held-out maximum "
                       + ", ".join(f"{k} {v * 1e3:.3g} mm" for k, v in errors.items()))
    poly_budget = POLYNOMIAL_SHARE * seconds if train["skip_degree"] != 0 else 0.0
    r = train["skip_reweightings"]

    if train["skip_degree"] == AUTO:
        chosen = 0
        for degree in range(MAX_DEGREE, 0, -1):
            count = monomials(m, degree)
            if count > MAX_MONOMIALS or polynomial_bytes(count) > memory:
                continue
            affordable = poly_budget / (polynomial_seconds(1, count, r))
            if affordable >= max(SAMPLES_PER_MONOMIAL * count, MIN_SAMPLES):
                chosen = degree
                break
        train["skip_degree"] = chosen
        count = monomials(m, chosen)
        reasons.append(
            f"train.skip_degree = {chosen}: the highest degree in {m} cable lengths with at most {MAX_MONOMIALS} "
            f"monomials ({count}) whose fit affords >= {SAMPLES_PER_MONOMIAL} samples per monomial in "
            f"{POLYNOMIAL_SHARE:.0%} of the {seconds:g} s budget" if chosen else
            f"train.skip_degree = 0: no polynomial degree fits {POLYNOMIAL_SHARE:.0%} of the {seconds:g} s budget")
    degree = train["skip_degree"]
    count = monomials(m, degree) if degree else 0

    if sample["train"] == AUTO:
        affordable = int(poly_budget / polynomial_seconds(1, count, r)) if degree else MAX_SAMPLES
        n = max(MIN_SAMPLES, min(MAX_SAMPLES, affordable))
        sample["train"] = int(round(n, -3)) if n >= 10_000 else n
        reasons.append(
            f"sample.train = {sample['train']}: " + (
                f"what the degree-{degree} fit ({count} monomials, {r} reweightings) affords in "
                f"{poly_budget:.0f} s, at most {MAX_SAMPLES}" if degree else f"no polynomial; at most {MAX_SAMPLES}"))
    n = sample["train"]
    if degree:
        reasons.append(f"  estimated polynomial fit: {polynomial_seconds(n, count, r):.0f} s, "
                       f"{polynomial_bytes(count) / 1e9:.2f} GB peak")

    if sample["test"] == AUTO:
        # No memory cap: the calibrate stage evaluates the split in row chunks (evaluation_bytes).
        sample["test"] = int(min(60_000, max(4_000, round(0.3 * n, -3))))
        reasons.append(f"sample.test = {sample['test']}: 30 % of the training poses, within [4000, 60000]")

    if train["hidden"] == AUTO:
        width = int(min(128, max(32, 8 * m)))
        train["hidden"] = [width, width]
        reasons.append(f"train.hidden = [{width}, {width}]: 8 units per cable ({m}), within [32, 128]")

    if train["epochs"] == AUTO:
        epoch = mlp_epoch_seconds(n, m, train, outputs)
        mlp_budget = seconds - (polynomial_seconds(n, count, r) if degree else 0.0)
        epochs = int(min(30, max(3, mlp_budget // max(epoch, 1e-9))))
        train["epochs"] = epochs
        reasons.append(f"train.epochs = {epochs}: ~{epoch:.1f} s an epoch, {max(mlp_budget, 0):.0f} s left of the budget, "
                       f"within [3, 30] (early stopping after {train['early_stopping_patience']} epochs without a better "
                       "validation maximum)")
    return replace(pipeline, params=params), reasons
