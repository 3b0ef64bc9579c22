"""The networks that guess reference-point positions from cable lengths (paper, section 3.1).

A model is G independent multilayer perceptrons evaluated side by side ("grouped"): G = f gives
the paper's one network per reference point (8 x 70 x 70 x 70 x 70 x 3 for IPAnema), G = 1 one
joint network for all f points. Each group maps the same normalised features to its own slice of
the (normalised) outputs, optionally plus a polynomial skip term
(started at the least-squares fit, so the MLP learns only what the polynomial misses).

Two implementations share one weight layout:

* `cdprkit.train.torch_network.torch_model(spec)` builds the trainable torch module (training only);
* `NumpyNetwork` evaluates saved weights in float64 numpy, so loading and using a bundle needs
  neither torch nor pickle.

Weights are named ``layers.{j}.weight`` (G, in, out) and ``layers.{j}.bias`` (G, 1, out),
``skip.weight`` (G, M, out) for the M monomials of the polynomial skip term and
``residual.scale`` (G, 1, out), the factor on the MLP's output when there is one; normalisation arrays are
``input.low``/``input.high`` (features) and ``output.mean``/``output.std`` (f*3 coordinates).
"""

from __future__ import annotations

import functools
import itertools
import json
from dataclasses import dataclass

import numpy as np

import cdprkit._core as _core

ACTIVATIONS = ("tanh", "relu", "silu", "gelu", "logistic")
FEATURES = ("lengths", "squared")


@dataclass(frozen=True)
class NetworkSpec:
    """Architecture of a grouped MLP: everything needed to rebuild it from its weights."""

    inputs: int                 # number of cables m
    points: int                 # number of reference points f
    groups: int                 # 1 (joint) or f (one network per reference point)
    hidden: tuple[int, ...]     # widths of the hidden layers
    activation: str = "tanh"
    features: str = "lengths"   # "lengths": l_i; "squared": l_i^2 (nearly linear in the positions)
    skip_degree: int = 0        # add a polynomial (all monomials up to this degree) of the normalised
                                # features to each group's output; 0: none, 1: linear

    def __post_init__(self):
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {ACTIVATIONS}, got {self.activation!r}")
        if self.features not in FEATURES:
            raise ValueError(f"features must be one of {FEATURES}, got {self.features!r}")
        object.__setattr__(self, "skip_degree", int(self.skip_degree))
        if not 0 <= self.skip_degree <= 6:
            raise ValueError(f"skip_degree must be in 0..6, got {self.skip_degree}")
        if self.groups not in (1, self.points):
            raise ValueError(f"groups must be 1 or the number of reference points {self.points}, got {self.groups}")

    @property
    def outputs(self) -> int:
        return 3 * self.points

    @property
    def outputs_per_group(self) -> int:
        return self.outputs // self.groups

    @property
    def widths(self) -> tuple[int, ...]:
        return (self.inputs, *self.hidden, self.outputs_per_group)

    def parameter_count(self) -> int:
        w = self.widths
        count = sum((a + 1) * b for a, b in zip(w[:-1], w[1:])) * self.groups
        if self.skip_degree:
            count += len(monomials(self.inputs, self.skip_degree)) * self.outputs
        return count

    def describe(self) -> str:
        layers = " x ".join(str(w) for w in self.widths)
        each = "one network per reference point" if self.groups > 1 else "one joint network"
        skip = f" + degree-{self.skip_degree} polynomial skip" if self.skip_degree else ""
        return f"{self.groups} x ({layers}) {self.activation}{skip}, {each}, features {self.features}"

    def to_dict(self) -> dict:
        return {
            "inputs": self.inputs,
            "points": self.points,
            "groups": self.groups,
            "hidden": list(self.hidden),
            "activation": self.activation,
            "features": self.features,
            "skip_degree": self.skip_degree,
        }

    @classmethod
    def from_dict(cls, data: dict) -> "NetworkSpec":
        return cls(**data)


def monomials(inputs: int, degree: int) -> list[tuple[int, ...]]:
    """Index tuples into [1, x_1, ..., x_m]: every monomial of degree <= `degree`, constant first."""
    return list(itertools.combinations_with_replacement(range(inputs + 1), degree))


@functools.lru_cache(maxsize=None)
def _monomial_steps(inputs: int, degree: int) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """For each level L = 2..degree: (parent column at level L-1, last factor) of every tuple."""
    steps = []
    previous = {t: i for i, t in enumerate(itertools.combinations_with_replacement(range(inputs + 1), 1))}
    for level in range(2, degree + 1):
        tuples = list(itertools.combinations_with_replacement(range(inputs + 1), level))
        steps.append((np.array([previous[t[:-1]] for t in tuples]), np.array([t[-1] for t in tuples])))
        previous = {t: i for i, t in enumerate(tuples)}
    return tuple(steps)


class MonomialBuffers:
    """A (rows, M) float64 buffer that the monomial build writes into, and a spare one, reused chunk
    after chunk.

    The build runs level by level on blocks of ROWS rows and writes each block's last level into
    the buffer, so besides the buffers only a row block's temporaries live; building each chunk as
    fresh whole-chunk arrays held about five row x M arrays at the peak (the 8-cable degree-6 fit:
    2.75 GB). Every entry is the same single product as before, so the values are bit for bit those
    of a fresh build.
    """

    ROWS = 256  # rows per block: its temporaries (about 3 x ROWS x M) stay in cache; faster than whole chunks

    def __init__(self, rows: int, inputs: int, degree: int):
        self.inputs, self.degree = inputs, degree
        self.steps = _monomial_steps(inputs, degree)
        count = len(self.steps[-1][0]) if self.steps else inputs + 1
        self._design, self._spare = np.empty((rows, count)), None

    def build(self, x: np.ndarray) -> np.ndarray:
        """(N, m) -> (N, M) values of all monomials up to the degree, N at most the buffer's rows: a
        C-contiguous view of the buffer, valid until the next build."""
        out = self._design[:len(x)]
        for start in range(0, len(x), self.ROWS):
            block = x[start:start + self.ROWS]
            extended = np.hstack([np.ones((len(block), 1)), block])
            values, target = extended, out[start:start + self.ROWS]
            if not self.steps:
                target[:] = extended
            for level, (parent, last) in enumerate(self.steps):
                final = level == len(self.steps) - 1
                values = np.multiply(values[:, parent], extended[:, last], out=target if final else None)
        return out

    def spare(self, rows: int) -> np.ndarray:
        """A second (rows, M) C-contiguous buffer, allocated on first use and kept: scratch for the
        weighted copy of the design in the weighted least-squares fit."""
        if self._spare is None:
            self._spare = np.empty_like(self._design)
        return self._spare[:rows]


def monomial_matrix(x: np.ndarray, degree: int) -> np.ndarray:
    """(N, m) -> (N, M) values of all monomials up to `degree` (column order of `monomials`).

    Built level by level (each monomial = a lower one times one factor): one multiply per column.
    """
    x = np.asarray(x, dtype=float)
    return MonomialBuffers(len(x), x.shape[1], degree).build(x)


EVALUATION_CHUNK = 4096  # rows per piece of polynomial_rows (train/sizing.py's memory model reads it)


def polynomial_rows(x: np.ndarray, weights: np.ndarray, degree: int, chunk: int = EVALUATION_CHUNK) -> np.ndarray:
    """monomial_matrix(x, degree) @ weights (weights (..., M, k) broadcast as np.matmul does), built
    `chunk` rows at a time so the (N, M) matrix never exists whole: memory is bounded by the chunk,
    not by N. The rows are split into equal parts (no small remainder); each output row comes from the
    same row and weights as in one piece, equal to rounding (BLAS may order a sum by the array's
    address; the trained bundles' calibration reports came out identical; tests/test_pipeline_memory.py)."""
    x = np.asarray(x, dtype=float)
    parts = max(1, -(-len(x) // chunk))
    bounds = np.linspace(0, len(x), parts + 1).round().astype(int)
    buffers = MonomialBuffers(int(np.diff(bounds).max(initial=0)), x.shape[1], degree)
    out = np.empty((*weights.shape[:-2], len(x), weights.shape[-1]))
    for start, stop in zip(bounds[:-1], bounds[1:]):
        out[..., start:stop, :] = np.matmul(buffers.build(x[start:stop]), weights)
    return out


def features(spec: NetworkSpec, lengths) -> np.ndarray:
    lengths = np.asarray(lengths, dtype=float)
    return lengths**2 if spec.features == "squared" else lengths


def _activation_np(name: str, x: np.ndarray) -> np.ndarray:
    if name == "tanh":
        return np.tanh(x)
    if name == "relu":
        return np.maximum(x, 0.0)
    if name == "logistic":
        return 0.5 * (1.0 + np.tanh(0.5 * x))
    if name == "silu":
        return x * (0.5 * (1.0 + np.tanh(0.5 * x)))
    if name == "gelu":  # exact (erf) form, as torch.nn.functional.gelu by default
        from math import erf, sqrt

        return 0.5 * x * (1.0 + np.vectorize(erf, otypes=[float])(x / sqrt(2.0)))
    raise ValueError(name)


class NumpyNetwork:
    """Saved weights evaluated in float64 numpy: lengths (N, m) -> reference points (N, f, 3).

    `network(lengths)` is the numpy reference; `network.predict(lengths, threads)` runs the same
    arithmetic compiled (cdprkit/cpp/include/cdprkit/network.hpp), which is what the solvers use.
    """

    def __init__(self, spec: NetworkSpec, arrays: dict[str, np.ndarray]):
        self.spec = spec
        self.arrays = {k: np.asarray(v, dtype=np.float64) for k, v in arrays.items()}
        missing = [k for k in weight_names(spec) if k not in self.arrays]
        if missing:
            raise KeyError(f"missing weights: {', '.join(missing)}")
        self._compiled = None
        self._layers = [
            (self.arrays[f"layers.{j}.weight"], self.arrays[f"layers.{j}.bias"]) for j in range(len(spec.hidden) + 1)
        ]
        for j, (w, b) in enumerate(self._layers):
            shape = (spec.groups, spec.widths[j], spec.widths[j + 1])
            if w.shape != shape or b.shape != (spec.groups, 1, shape[2]):
                raise ValueError(f"layers.{j}: expected weight {shape}, got {w.shape} / bias {b.shape}")

    def compiled(self):
        """The same network as a compiled forward pass (`cdprkit._core.Network`), built once."""
        if self._compiled is None:
            spec, a = self.spec, self.arrays
            steps = _monomial_steps(spec.inputs, spec.skip_degree) if spec.skip_degree else ()
            self._compiled = _core.Network(
                inputs=spec.inputs, outputs=spec.outputs, groups=spec.groups, squared=spec.features == "squared",
                activation=spec.activation, widths=list(spec.widths),
                arrays={k: np.ascontiguousarray(a[k], dtype=np.float64) for k in weight_names(spec)},
                monomials=[(np.ascontiguousarray(p, dtype=np.int64), np.ascontiguousarray(q, dtype=np.int64))
                           for p, q in steps],
            )
        return self._compiled

    def predict(self, lengths, threads: int = 1) -> np.ndarray:
        """Reference points (N, f, 3) for lengths (N, m) with the compiled forward pass."""
        lengths = np.ascontiguousarray(lengths, dtype=np.float64)
        return self.compiled().predict(lengths, int(threads)).reshape(len(lengths), self.spec.points, 3)

    def normalised_features(self, lengths) -> np.ndarray:
        low, high = self.arrays["input.low"], self.arrays["input.high"]
        return 2.0 * (features(self.spec, lengths) - low) / (high - low) - 1.0

    def __call__(self, lengths) -> np.ndarray:
        lengths = np.asarray(lengths, dtype=float)
        single = lengths.ndim == 1
        x = self.normalised_features(np.atleast_2d(lengths))
        h = np.broadcast_to(x, (self.spec.groups, *x.shape))
        last = len(self._layers) - 1
        for j, (w, b) in enumerate(self._layers):
            h = np.matmul(h, w) + b
            if j < last:
                h = _activation_np(self.spec.activation, h)
        if self.spec.skip_degree:
            # in row chunks: a degree-6 term on a whole test split would be several GB at once
            h = h * self.arrays["residual.scale"] + polynomial_rows(x, self.arrays["skip.weight"], self.spec.skip_degree)
        y = np.concatenate(list(h), axis=-1)  # (N, f*3), group g owns columns [g*k, (g+1)*k)
        y = y * self.arrays["output.std"] + self.arrays["output.mean"]
        points = y.reshape(len(x), self.spec.points, 3)
        return points[0] if single else points


def weight_names(spec: NetworkSpec) -> list[str]:
    names = [f"layers.{j}.{kind}" for j in range(len(spec.hidden) + 1) for kind in ("weight", "bias")]
    if spec.skip_degree:
        names += ["skip.weight", "residual.scale"]
    return names + ["input.low", "input.high", "output.mean", "output.std"]


# --- safetensors files ------------------------------------------------------------------------

def save_network(path, spec: NetworkSpec, arrays: dict[str, np.ndarray]) -> None:
    """Write weights and normalisation as safetensors (float32 weights, float64 normalisation)."""
    from safetensors.numpy import save_file

    tensors = {}
    for name in weight_names(spec):
        value = np.ascontiguousarray(arrays[name])
        # Trained weights are float32; the least-squares polynomial and normalisation keep float64.
        dtype = np.float64 if name.startswith(("input.", "output.", "skip.", "residual.")) else np.float32
        tensors[name] = value.astype(dtype)
    save_file(tensors, str(path), metadata={"cdprkit.network": json.dumps(spec.to_dict(), sort_keys=True)})


def load_network(path) -> NumpyNetwork:
    """Read a safetensors network (no code is executed: safetensors holds only arrays and text)."""
    from safetensors import safe_open

    with safe_open(str(path), framework="numpy") as handle:
        metadata = handle.metadata() or {}
        if "cdprkit.network" not in metadata:
            raise ValueError("no 'cdprkit.network' architecture in the safetensors metadata")
        spec = NetworkSpec.from_dict(json.loads(metadata["cdprkit.network"]))
        arrays = {name: handle.get_tensor(name) for name in handle.keys()}
    return NumpyNetwork(spec, arrays)
