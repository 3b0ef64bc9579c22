"""Levenberg-Marquardt forward kinematics (Pott 2010; paper, equation 2), compiled from casadi.

The residual Psi_i = ||a_i - r - R b_i||^2 - l_i^2 and its Jacobian are generated as C by casadi
(`cdprkit.lm.build_lm_functions`), compiled together with a small LM loop (`lm_driver.c`) by the
system C compiler into a shared library, and cached under the hash of the exact source and
compiler command. Each pose is timed inside the compiled code. Without a C compiler the same
iteration runs on casadi's own evaluator (the `lm_step` function), much slower.

LM is fast and uncertified: it converges to *a* pose near its start, which may be the wrong
solution, and says nothing about other solutions. Statuses: `converged` (every cable's length
error below the tolerance), `not_converged` (iteration limit reached or no further progress: the
lengths may fit no pose near the start), `invalid_input`.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
import threading
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..model.geometry import Geometry
from ..model.rotations import rotation_xyz
from ..util.atomic import write_bytes
from .lm_casadi import build_lm_functions

STATUS_NAMES = {0: "converged", 1: "not_converged", 2: "not_converged", 3: "invalid_input"}
DEFAULT_TOLERANCE = 1e-9  # metres of cable length: far below the paper's 1e-5 m accuracy
DEFAULT_MAX_ITERATIONS = 50


def cache_dir() -> Path:
    """Where compiled solvers are kept: $CDPRKIT_CACHE_DIR, else ~/.cache/cdprkit."""
    root = os.environ.get("CDPRKIT_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "cdprkit")
    return Path(root) / "lm"


@dataclass(frozen=True)
class LMBatch:
    """Results of many LM solves, in input order."""

    position: np.ndarray     # (N, 3)
    angles: np.ndarray       # (N, 3) XYZ, radians
    status: np.ndarray       # (N,) int codes, see STATUS_NAMES
    iterations: np.ndarray   # (N,) iterations (one Jacobian evaluation each)
    error: np.ndarray        # (N,) largest cable length error |psi_i| / (2 l_i), metres
    time_s: np.ndarray       # (N,) solver time per pose, measured inside the compiled code

    @property
    def rotation(self) -> np.ndarray:
        return rotation_xyz(self.angles)

    def status_name(self, k: int) -> str:
        return STATUS_NAMES[int(self.status[k])]


def geometric_start(geometry: Geometry, lengths) -> np.ndarray:
    """A start without a network: centre of the box where every cable's reach overlaps.

    Cable i bounds the position by ||a_i - r|| <= l_i + ||b_i||; the intersection of these cubes
    with the workspace is a box, and its centre (with the workspace's middle angles) is the start.
    Returns (N, 6) = (r, XYZ angles) for lengths (N, m).
    """
    lengths = np.atleast_2d(np.asarray(lengths, dtype=float))
    reach = lengths + np.linalg.norm(geometry.platform_points, axis=1)
    ws = geometry.workspace
    lower = np.maximum(np.max(geometry.anchors[None] - reach[..., None], axis=1), ws.position_min)
    upper = np.minimum(np.min(geometry.anchors[None] + reach[..., None], axis=1), ws.position_max)
    centre = np.where(lower <= upper, 0.5 * (lower + upper), ws.centre)
    angles = np.broadcast_to(0.5 * (ws.rotation_min + ws.rotation_max), centre.shape)
    return np.concatenate([centre, angles], axis=1)


class LMSolver:
    """The compiled LM solver of one geometry. Thread-safe; `solve_batch` uses several threads."""

    def __init__(self, geometry: Geometry, compiler: str | None = None):
        self.geometry = geometry
        self.m = geometry.num_cables
        self._functions = build_lm_functions(geometry, iterations=1)
        self._library = None
        self.backend = "casadi"
        compiler = compiler if compiler is not None else os.environ.get("CC", "cc")
        if compiler and shutil.which(shlex.split(compiler)[0]):
            self._library = self._compile(compiler)
            self.backend = "compiled"
        self._lock = threading.Lock()

    # --- compilation -------------------------------------------------------------------------
    def _source(self) -> str:
        import casadi as ca

        x, lengths = ca.SX.sym("x", 6), ca.SX.sym("l", self.m)
        f = self._functions
        rj = ca.Function("cdprkit_lm_rj", [x, lengths],
                         [f["residual"](x, lengths), ca.densify(f["jacobian"](x, lengths))])
        with tempfile.TemporaryDirectory() as tmp:
            generator = ca.CodeGenerator("cdprkit_lm_rj.c", {"with_header": False, "main": False})
            generator.add(rj)
            generator.generate(tmp + os.sep)
            generated = Path(tmp, "cdprkit_lm_rj.c").read_text()
        driver = resources.files("cdprkit.fk").joinpath("lm_driver.c").read_text()
        sizes = "".join(
            f"#define LM_SZ_{name.upper()} {max(1, int(getattr(rj, 'sz_' + name)()))}\n"
            for name in ("arg", "res", "iw", "w")
        )
        return f"{generated}\n#define CDPRKIT_M {self.m}\n{sizes}{driver}"

    def _compile(self, compiler: str):
        source = self._source()
        command = shlex.split(compiler) + ["-O2", "-fPIC", "-shared"]
        key = hashlib.sha256((source + "\0" + " ".join(command)).encode()).hexdigest()[:24]
        folder = cache_dir()
        library = folder / f"lm_{key}.so"
        if not library.exists():
            folder.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=folder) as tmp:
                src, out = Path(tmp, "lm.c"), Path(tmp, "lm.so")
                src.write_text(source)
                proc = subprocess.run(command + ["-o", str(out), str(src), "-lm"], capture_output=True, text=True)
                if proc.returncode != 0:
                    raise RuntimeError(f"compiling the LM solver failed:\n{proc.stderr.strip()}")
                # atomic: concurrent builds of the same key are harmless
                write_bytes(library, out.read_bytes(), force=True)
        lib = ctypes.CDLL(str(library))
        dptr, iptr = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
        lib.cdprkit_lm_batch.argtypes = [ctypes.c_int, dptr, dptr, ctypes.c_int, ctypes.c_double,
                                         iptr, iptr, dptr, dptr]
        lib.cdprkit_lm_batch.restype = ctypes.c_int
        if lib.cdprkit_lm_cables() != self.m:
            raise RuntimeError(f"{library}: compiled for another cable count")
        return lib

    # --- solving -----------------------------------------------------------------------------
    def solve_batch(self, lengths, start=None, tolerance: float = DEFAULT_TOLERANCE,
                    max_iterations: int = DEFAULT_MAX_ITERATIONS, threads: int = 2) -> LMBatch:
        """LM for lengths (N, m) from starts (N, 6) = (r, XYZ angles); geometric starts if None."""
        lengths = np.ascontiguousarray(np.atleast_2d(np.asarray(lengths, dtype=float)))
        if lengths.ndim != 2 or lengths.shape[1] != self.m:
            raise ValueError(f"lengths must be (N, {self.m}), got {lengths.shape}")
        n = len(lengths)
        x = np.array(geometric_start(self.geometry, lengths) if start is None else start, dtype=float)
        x = np.ascontiguousarray(x.reshape(n, 6))
        status = np.zeros(n, dtype=np.intc)
        iterations = np.zeros(n, dtype=np.intc)
        error = np.zeros(n)
        time_s = np.zeros(n)
        if self._library is None:
            self._solve_casadi(lengths, x, tolerance, max_iterations, status, iterations, error, time_s)
        else:
            # ctypes releases the GIL during the call, so slices run in parallel threads.
            parts = np.array_split(np.arange(n), max(1, min(threads, n)))
            workers = [threading.Thread(target=self._solve_slice,
                                        args=(p, lengths, x, tolerance, max_iterations, status, iterations, error, time_s))
                       for p in parts if len(p)]
            for w in workers:
                w.start()
            for w in workers:
                w.join()
        return LMBatch(x[:, :3].copy(), x[:, 3:].copy(), status, iterations, error, time_s)

    def _solve_slice(self, part, lengths, x, tol, max_iter, status, iterations, error, time_s):
        lo, hi = int(part[0]), int(part[-1]) + 1
        dp = lambda a: a[lo:hi].ctypes.data_as(ctypes.POINTER(ctypes.c_double))  # noqa: E731
        ip = lambda a: a[lo:hi].ctypes.data_as(ctypes.POINTER(ctypes.c_int))  # noqa: E731
        self._library.cdprkit_lm_batch(hi - lo, dp(lengths), dp(x), max_iter, tol,
                                       ip(status), ip(iterations), dp(error), dp(time_s))

    def _solve_casadi(self, lengths, x, tol, max_iter, status, iterations, error, time_s):
        import time

        step, residual = self._functions["lm_step"], self._functions["residual"]
        for k in range(len(lengths)):
            start = time.perf_counter()
            l = lengths[k]
            if not (np.all(np.isfinite(l)) and np.all(l > 0)):
                status[k], error[k] = 3, np.nan
                continue
            xk, mu, count = x[k], 1e-3, 0
            err = np.max(np.abs(np.asarray(residual(xk, l)).ravel()) / (2 * l))
            while err >= tol and count < max_iter:
                nxt, mu, _ = step(xk, l, mu)
                xk, mu, count = np.asarray(nxt).ravel(), float(mu), count + 1
                err = np.max(np.abs(np.asarray(residual(xk, l)).ravel()) / (2 * l))
            x[k], iterations[k], error[k] = xk, count, err
            status[k] = 0 if err < tol else 1
            time_s[k] = time.perf_counter() - start
