"""Pipeline fields set to `auto`, chosen from the design and a training-time budget.

The costs are a model of the work, not a measurement: a least-squares pass over N samples with M
monomials costs about N (2 M² / FLOPS + M · MONOMIAL_S), and an MLP epoch about N · 6 · parameters /
TORCH_FLOPS. Both rates were measured on this project's 2-core machine under load (degree 4-6 fits:
22-31 GFLOP/s; the default pipeline on IPAnema 3 spent 242 s on 3 fits of 190,000 samples x 1287
monomials) and rounded down, so estimates err long. The choice is deterministic (no timing at run
time), so a design and a pipeline always resolve to the same values and the same cache keys.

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
- test samples (`sample.test: auto`): 30 % of the training samples, within [4,000, 60,000];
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

FLOPS = 20e9                # dense float64 matrix products, numpy, 2 cores
MONOMIAL_S = 1e-7           # building / evaluating one monomial of one sample, seconds
TORCH_FLOPS = 1e9           # small-batch MLP training in torch, one thread (63,000 samples, 12 x 96 x 96 x 12: 3.5 s an epoch)
POLYNOMIAL_SHARE = 0.6      # of the budget; the rest goes to the MLP
SAMPLES_PER_MONOMIAL = 30
MAX_SAMPLES = 200_000
MIN_SAMPLES = 5_000
MAX_MONOMIALS = 6000        # as stages.MAX_MONOMIALS: beyond it memory and time outgrow the gain
MAX_DEGREE = 6
CHUNK = 20_000              # rows per least-squares chunk (training.least_squares_polynomial)
PILOT_TRAIN, PILOT_TEST, PILOT_DEGREE = 6000, 3000, 2


def monomials(inputs: int, degree: int) -> int:
    return comb(inputs + degree, degree)


def polynomial_seconds(samples: int, count: int, reweightings: int) -> float:
    """Estimated time of the minimax fit: (1 + r) least-squares passes, r residual passes, 1 final pass."""
    fit = 2.0 * count * count / FLOPS + count * MONOMIAL_S
    return samples * ((1 + reweightings) * fit + (reweightings + 1) * count * MONOMIAL_S)


def polynomial_bytes(count: int) -> float:
    """Peak memory of the chunked fit: a design chunk, its weighted copy, the Gram matrix."""
    return 8.0 * (2 * CHUNK * count + count * count)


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
