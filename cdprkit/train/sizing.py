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
- test samples (`sample.test: auto`): 30 % of the training samples, within [4,000, 60,000], and no
  more than the memory budget lets the calibrate stage evaluate in one piece (`evaluation_bytes`);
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

from ..fk.network import monomial_matrix
from ..model.geometry import Geometry
from ..model.reference_points import choose_reference_points
from . import stages as st
from .params import AUTO, Pipeline

# What tests/benchmarks/bench_sizing.py measured on this machine (niced, load average 3-7), which the
# rates below are calibrated on; tests/test_designs.py keeps every estimate within [TIME_MARGIN, 2] times
# its measurement (memory: [1, 1.2]; it does not vary with the load). Fits: (cables, degree, samples,
# CPU seconds of all threads, peak resident bytes the fit added), 2 reweightings and the final pass.
MEASURED_FITS = (           # the larger CPU time of two runs (they differed by up to 10 %)
    (8, 4, 40_000, 6.2, 0.54e9),
    (6, 6, 40_000, 9.2, 0.89e9),
    (10, 4, 40_000, 9.7, 0.92e9),
    (8, 5, 40_000, 14.9, 1.19e9),
    (12, 4, 40_000, 23.4, 1.67e9),
    (8, 6, 40_000, 58.1, 2.75e9),
)
# The numpy network's polynomial term evaluated on rows in one piece, as the calibrate stage evaluates the
# test split: (cables, degree, rows, peak resident bytes it added).
MEASURED_EVALUATIONS = ((8, 6, 40_000, 3.30e9), (8, 5, 40_000, 1.40e9), (12, 4, 40_000, 1.90e9), (6, 6, 40_000, 1.04e9))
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
# The fit's peak: about 0.10 GB + 5.3 chunk-sized arrays (MEASURED_FITS); these err long by 4-13 %.
CHUNK_COPIES = 5.5
FIT_OVERHEAD_BYTES = 0.15e9
# The evaluation's peak: 3.3-3.5 row x monomial arrays (MEASURED_EVALUATIONS); this errs long by 5-13 %.
EVALUATION_COPIES = 3.7
PILOT_TRAIN, PILOT_TEST, PILOT_DEGREE = 6000, 3000, 2


def monomials(inputs: int, degree: int) -> int:
    return comb(inputs + degree, degree)


def polynomial_seconds(samples: int, count: int, reweightings: int) -> float:
    """Estimated time of the minimax fit: (1 + r) least-squares passes, r residual passes, 1 final pass."""
    fit = 2.0 * count * count / FLOPS + count * MONOMIAL_S
    return samples * ((1 + reweightings) * fit + (reweightings + 1) * count * MONOMIAL_S)


def polynomial_bytes(count: int) -> float:
    """Peak memory the chunked fit adds: about CHUNK_COPIES chunk-sized arrays at once (the level-by-level
    monomial build's gathered columns and product, then the weighted copy), the Gram matrix, and
    FIT_OVERHEAD_BYTES (BLAS buffers, per-sample residuals)."""
    return 8.0 * (CHUNK_COPIES * CHUNK * count + count * count) + FIT_OVERHEAD_BYTES


def evaluation_bytes(rows: int, count: int) -> float:
    """Peak memory of the numpy network's polynomial term on `rows` rows at once (the monomial build's
    gathered columns and product): what the calibrate stage adds when it evaluates the test split."""
    return 8.0 * EVALUATION_COPIES * rows * count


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
        wanted = int(min(60_000, max(4_000, round(0.3 * n, -3))))
        # An `auto` degree passed the fit's memory check, which leaves room for 29,000 rows or more; the
        # floor only keeps an explicit degree on a tiny budget from an empty test split.
        cap = max(1000, int(memory // evaluation_bytes(1, count)) // 1000 * 1000) if degree else wanted
        sample["test"] = min(wanted, cap)
        reasons.append(f"sample.test = {sample['test']}: 30 % of the training poses, within [4000, 60000]" + (
            f", at most {cap} so that evaluating them in one piece ({evaluation_bytes(cap, count) / 1e9:.2f} GB) "
            f"stays within the {budget['memory_gb']:g} GB memory budget" if cap < wanted else ""))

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
