"""Supervised training of the reference-point networks (paper, section 3.1), seeded and deterministic.

`train_network` is a plain function: arrays and a parameter mapping in, weights and a history out.
The pipeline's train stage calls it; tests call it directly.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
import torch
from tqdm import tqdm

from ..fk.network import MonomialBuffers, NetworkSpec, NumpyNetwork, features
from .torch_network import torch_model, torch_state_arrays


@dataclass
class TrainingResult:
    spec: NetworkSpec
    arrays: dict[str, np.ndarray]          # weights and normalisation, as `nn.save_network` writes them
    history: dict[str, list] = field(default_factory=dict)
    best_epoch: int = 0
    seconds: float = 0.0
    stopped_early: bool = False

    def network(self) -> NumpyNetwork:
        return NumpyNetwork(self.spec, self.arrays)


def _lr_factor(schedule: str, epoch_float: float, epochs: int, warmup: float, final_fraction: float) -> float:
    """Learning-rate multiplier at a (fractional) epoch."""
    if warmup > 0 and epoch_float < warmup:
        return max(epoch_float / warmup, 1e-3)
    if schedule == "constant":
        return 1.0
    progress = min(max((epoch_float - warmup) / max(epochs - warmup, 1e-12), 0.0), 1.0)
    if schedule == "cosine":
        return final_fraction + (1.0 - final_fraction) * 0.5 * (1.0 + math.cos(math.pi * progress))
    if schedule == "exponential":
        return final_fraction**progress
    raise ValueError(f"unknown schedule {schedule!r}")


def _loss(predicted, target, power: float):
    """Mean |error|^power over the (normalised) outputs; higher powers weigh the worst samples more."""
    diff = predicted - target
    if power == 2:
        return diff.square().mean()
    return diff.abs().pow(power).mean()


def _chunked_polynomial(x: np.ndarray, coeffs: np.ndarray, degree: int, chunk: int = 20_000) -> np.ndarray:
    out = np.empty((len(x), coeffs.shape[1]))
    buffers = MonomialBuffers(min(chunk, len(x)), x.shape[1], degree)
    for start in range(0, len(x), chunk):
        out[start:start + chunk] = buffers.build(x[start:start + chunk]) @ coeffs
    return out


def least_squares_polynomial(
    x: np.ndarray, y: np.ndarray, degree: int, weights: np.ndarray | None = None, chunk: int = 20_000
) -> np.ndarray:
    """Coefficients (M, outputs) of the (weighted) least-squares polynomial fit, by chunked normal equations.

    The chunks' design matrices are built in two reused buffers (`MonomialBuffers`), the weighted
    copy in the spare one: the same numbers and the same products as fresh arrays, in about 2
    chunk-sized arrays instead of 5.
    """
    gram, rhs = 0.0, 0.0
    buffers = MonomialBuffers(min(chunk, len(x)), x.shape[1], degree)
    for start in range(0, len(x), chunk):
        design = buffers.build(x[start:start + chunk])
        weighted = design if weights is None else np.multiply(
            design, weights[start:start + chunk, None], out=buffers.spare(len(design)))
        gram = gram + weighted.T @ design
        rhs = rhs + weighted.T @ y[start:start + chunk]
    ridge = 1e-10 * np.trace(gram) / len(gram)  # only guards against exactly singular designs
    return np.linalg.solve(gram + ridge * np.eye(len(gram)), rhs)


def minimax_polynomial(x: np.ndarray, y: np.ndarray, degree: int, reweightings: int) -> np.ndarray:
    """Least squares, then `reweightings` Lawson steps towards the smallest maximum error.

    Lawson's iteration multiplies each sample's weight by its squared (normalised, worst-output)
    residual and refits; the bound is set by the maximum error, so trading a little mean error for
    a lower maximum is the right trade (on IPAnema 3, degree 5: test maximum 0.98 -> 0.58 mm).
    """
    weights = None
    coeffs = least_squares_polynomial(x, y, degree)
    for _ in range(reweightings):
        residual = np.abs(y - _chunked_polynomial(x, coeffs, degree))
        worst = (residual / np.maximum(residual.std(axis=0), 1e-300)).max(axis=1)
        weights = (np.ones(len(x)) if weights is None else weights) * np.maximum(worst, 1e-3) ** 2
        weights /= weights.mean()
        coeffs = least_squares_polynomial(x, y, degree, weights)
    return coeffs


class _Scaling:
    """Inputs to [-1, 1] and outputs to zero mean, unit spread, from the training split only."""

    def __init__(self, feats: np.ndarray, targets: np.ndarray):
        self.low, high = feats.min(axis=0), feats.max(axis=0)
        self.span = np.where(high - self.low > 0, high - self.low, 1.0)
        self.high = self.low + self.span
        self.mean, std = targets.mean(axis=0), targets.std(axis=0)
        self.std = np.where(std > 0, std, 1.0)

    def inputs(self, feats: np.ndarray) -> np.ndarray:
        return 2.0 * (feats - self.low) / self.span - 1.0

    def outputs(self, targets: np.ndarray) -> np.ndarray:
        return (targets - self.mean) / self.std

    def arrays(self) -> dict[str, np.ndarray]:
        return {"input.low": self.low, "input.high": self.high, "output.mean": self.mean, "output.std": self.std}


def _optimizer(params: dict, trainable):
    lr, name = params["learning_rate"], params["optimizer"]
    if name == "adam":
        return torch.optim.Adam(trainable, lr=lr, weight_decay=params["weight_decay"])
    if name == "adamw":
        return torch.optim.AdamW(trainable, lr=lr, weight_decay=params["weight_decay"])
    if name == "sgd":
        return torch.optim.SGD(trainable, lr=lr, momentum=params["momentum"], weight_decay=params["weight_decay"])
    raise ValueError(f"unknown optimizer {name!r}")  # validated earlier; kept for direct callers


class _Monitor:
    """The per-epoch history, and the best epoch's weights by the monitored validation error."""

    def __init__(self, model, optimizer, evaluate, monitor: str, start: float):
        self.model, self.optimizer, self.evaluate, self.monitor, self.start = model, optimizer, evaluate, monitor, start
        self.history = {"epoch": [], "train_loss": [], "val_rms": [], "val_max": [], "learning_rate": [], "seconds": []}
        self.best, self.best_epoch, self.best_state, self.since_best = math.inf, 0, None, 0

    def record(self, epoch: int, loss: float, has_validation: bool) -> None:
        val_rms, val_max = self.evaluate()
        for key, value in (("epoch", epoch), ("train_loss", loss), ("val_rms", val_rms), ("val_max", val_max),
                           ("learning_rate", self.optimizer.param_groups[0]["lr"]),
                           ("seconds", time.perf_counter() - self.start)):
            self.history[key].append(value)
        score = val_max if self.monitor == "val_max" else val_rms
        if not has_validation or score < self.best:
            self.best, self.best_epoch, self.since_best = score, epoch, 0
            self.best_state = {k: v.detach().clone() for k, v in self.model.state_dict().items()}
        else:
            self.since_best += 1

    def postfix(self) -> dict[str, str]:
        h = self.history
        return {"loss": f"{h['train_loss'][-1]:.3g}", "val_rms": f"{h['val_rms'][-1] * 1e3:.3f}mm",
                "val_max": f"{h['val_max'][-1] * 1e3:.2f}mm"}


def train_network(
    spec: NetworkSpec,
    lengths: np.ndarray,
    points: np.ndarray,
    params: dict,
    progress: bool = True,
    description: str = "train",
) -> TrainingResult:
    """Fit the networks of `spec` to map lengths (N, m) to reference points (N, f, 3).

    `params` holds the `train` section of a pipeline (see `cdprkit.train.params`). A fraction
    `validation_fraction` of the samples is held out (never trained on) to pick the best epoch by
    `monitor` and to stop early after `early_stopping_patience` epochs without improvement.
    """
    start = time.perf_counter()
    torch.manual_seed(params["seed"])
    try:
        torch.use_deterministic_algorithms(True)
    except Exception:  # pragma: no cover - older torch builds
        pass
    rng = np.random.default_rng(params["seed"])

    lengths = np.asarray(lengths, dtype=float)
    targets = np.asarray(points, dtype=float).reshape(len(lengths), -1)
    order = rng.permutation(len(lengths))
    n_val = int(round(params["validation_fraction"] * len(lengths)))
    val_idx, fit_idx = order[:n_val], order[n_val:]

    feats = features(spec, lengths)
    scaling = _Scaling(feats[fit_idx], targets[fit_idx])
    x_all, y_all = scaling.inputs(feats), scaling.outputs(targets)

    # With a polynomial skip term, the polynomial is fitted first by least squares (float64, then
    # frozen) and the MLP learns its residual, divided by the residual's spread per output so its
    # targets are O(1) (float32 training cannot resolve a 1e-4 residual on top of O(1) outputs,
    # and Adam's epsilon would swallow the tiny gradients). Epoch 0 is the polynomial alone.
    base_fit, base_val = np.zeros((len(fit_idx), spec.outputs)), np.zeros((len(val_idx), spec.outputs))
    scale = np.ones(spec.outputs)
    k = spec.outputs_per_group
    if spec.skip_degree:
        coeffs = minimax_polynomial(x_all[fit_idx], y_all[fit_idx], spec.skip_degree, params["skip_reweightings"])
        base_fit = _chunked_polynomial(x_all[fit_idx], coeffs, spec.skip_degree)
        base_val = _chunked_polynomial(x_all[val_idx], coeffs, spec.skip_degree)
        scale = np.maximum((y_all[fit_idx] - base_fit).std(axis=0), 1e-12)
    model = torch_model(replace(spec, skip_degree=0))
    if spec.skip_degree:
        with torch.no_grad():
            model.layers[-1].weight.mul_(params["residual_init_scale"])
            model.layers[-1].bias.mul_(params["residual_init_scale"])

    x_fit = torch.from_numpy(x_all[fit_idx].astype(np.float32))
    y_fit = torch.from_numpy(((y_all[fit_idx] - base_fit) / scale).astype(np.float32))
    x_val = torch.from_numpy(x_all[val_idx].astype(np.float32))
    y_val_m = targets[val_idx]  # metres, for the monitored errors

    def evaluate() -> tuple[float, float]:
        if n_val == 0:
            return float("nan"), float("nan")
        with torch.no_grad():
            pred = (base_val + scale * model(x_val).double().numpy()) * scaling.std + scaling.mean
        err = np.abs(pred - y_val_m)
        return float(np.sqrt(np.mean(err**2))), float(err.max())

    optimizer = _optimizer(params, [p for p in model.parameters() if p.requires_grad])
    monitor = _Monitor(model, optimizer, evaluate, params["monitor"], start)
    model.eval()
    with torch.no_grad():
        initial = _loss(model(x_fit), y_fit, params["loss_power"])
    monitor.record(0, float(initial), n_val > 0)  # epoch 0: the initial weights (the least-squares polynomial, if any)
    stopped_early = _fit(model, optimizer, monitor, x_fit, y_fit, params, n_val > 0, progress, description)
    if monitor.best_state is not None:
        model.load_state_dict(monitor.best_state)
    arrays = torch_state_arrays(model)
    if spec.skip_degree:
        arrays["skip.weight"] = np.stack([coeffs[:, g * k:(g + 1) * k] for g in range(spec.groups)])
        arrays["residual.scale"] = np.stack([scale[None, g * k:(g + 1) * k] for g in range(spec.groups)])
    arrays.update(scaling.arrays())
    return TrainingResult(spec, arrays, monitor.history, monitor.best_epoch, time.perf_counter() - start, stopped_early)


def _fit(model, optimizer, monitor: _Monitor, x_fit, y_fit, params: dict, has_validation: bool,
         progress: bool, description: str) -> bool:
    """The epochs of minibatch descent with the learning-rate schedule; True when stopped early."""
    epochs, batch, lr = params["epochs"], params["batch_size"], params["learning_rate"]
    batches = max(1, math.ceil(len(x_fit) / batch))
    generator = torch.Generator().manual_seed(params["seed"])
    patience = params["early_stopping_patience"]
    bar = tqdm(total=epochs, desc=description, unit="epoch", leave=False, dynamic_ncols=True) if progress else None
    try:
        for epoch in range(epochs):
            model.train()
            perm = torch.randperm(len(x_fit), generator=generator)
            total = 0.0
            for b in range(batches):
                factor = _lr_factor(params["schedule"], epoch + b / batches, epochs, params["warmup_epochs"], params["final_lr_fraction"])
                for group in optimizer.param_groups:
                    group["lr"] = lr * factor
                idx = perm[b * batch:(b + 1) * batch]
                loss = _loss(model(x_fit[idx]), y_fit[idx], params["loss_power"])
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
                total += float(loss.detach()) * len(idx)
            model.eval()
            monitor.record(epoch + 1, total / len(x_fit), has_validation)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(**monitor.postfix())
            if patience and monitor.since_best >= patience:
                return True
    finally:
        if bar is not None:
            bar.close()
    return False
