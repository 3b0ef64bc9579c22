import enum
import types
from typing import Any

import numpy as np
from numpy.typing import NDArray

def inverse_kinematics(
    anchors: NDArray[np.float64],
    platform: NDArray[np.float64],
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
) -> NDArray[np.float64]: ...

def worst_cable(
    anchors: NDArray[np.float64],
    platform: NDArray[np.float64],
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
    residuals: NDArray[np.float64],
) -> NDArray[np.int64]: ...
def encloses(cables: int, tolerance: float) -> bool: ...
def rigid_fit(body: NDArray[np.float64], points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]: ...
def set_result_type(cls: type) -> None: ...

# ---- statuses (cdprkit/cpp/include/cdprkit/status.hpp) ----

class Status(enum.Enum):
    unique = 0
    multiple = 1
    none = 2
    undecided = 3
    invalid_input = 4

STATUS_NAMES: tuple[str, ...]  # index = status code of solve_batch_arrays
CERTIFYING_STATUSES: tuple[str, ...]
STATUS_MEANINGS: dict[str, str]

# ---- interval core (cdprkit/cpp/include/cdprkit/*.hpp, cdprkit/cpp/src/solver.cpp) ----

class SolverParams:
    FIELDS: tuple[str, ...]
    accuracy: float
    tolerance: float
    min_tolerance: float
    hc4_ratio: float
    hc4_max_iter: int
    newton: bool
    newton_size: float
    prove: bool
    prove_size: float
    newton_iterations: int
    bisector: str  # "smear" or "widest"
    buffer: str  # "lifo" or "fifo"
    max_boxes: int
    max_time_s: float
    fast_proof: bool
    widen: bool  # proven domains grown over wide boxes by injectivity (H-matrix test)
    reuse_rows: bool
    model_rows: bool  # fast proof: the model's square subsystem (home pose) while well conditioned
    enclose: bool  # length tolerance: witness and enclosure in pose coordinates, no branching
    growth: float  # enclose: the pose box's reach beyond the fit, in spreads
    enclose_ratio: float  # enclose: contract again while the box keeps less than this
    enclose_splits: int  # enclose: parts contracted apart when the enclosure touches the searched box
    fit_only: bool  # enclose: only the least-squares pose (an estimate, status undecided)
    prove_inconsistent: bool  # enclose: without a witness, prove that no pose fits (else stop: undecided)
    def __init__(self) -> None: ...

class Network:
    def __init__(
        self,
        *,
        inputs: int,
        outputs: int,
        groups: int,
        squared: bool,
        activation: str,
        widths: list[int],
        arrays: dict[str, NDArray[np.float64]],
        monomials: list[tuple[NDArray[np.int64], NDArray[np.int64]]] = ...,
    ) -> None: ...
    def predict(self, lengths: NDArray[np.float64], threads: int = 1) -> NDArray[np.float64]: ...

class IntervalModel:
    num_cables: int
    num_reference_points: int
    num_unknowns: int
    num_equations: int
    handedness: int
    @property
    def model_error(self) -> NDArray[np.float64]: ...
    def __init__(
        self,
        anchors: NDArray[np.float64],
        platform: NDArray[np.float64],
        conversion: NDArray[np.float64],
        reference: NDArray[np.float64],
        handedness: int,
    ) -> None: ...
    def pose_region_box(
        self,
        position_min: NDArray[np.float64],
        position_max: NDArray[np.float64],
        angles_min: NDArray[np.float64],
        angles_max: NDArray[np.float64],
        split: int = 4,
    ) -> NDArray[np.float64]: ...
    # solve: {status, reason, boxes, proofs, time_s, solutions: [{box, domain, proven, position}],
    # injective, searched; with enclose also fit (3f,) and pose_box (6, 2)}
    def solve(self, lengths: NDArray[np.float64], region: NDArray[np.float64], params: SolverParams) -> dict: ...
    def solve_batch(
        self, lengths: NDArray[np.float64], regions: NDArray[np.float64], params: SolverParams, threads: int = 1
    ) -> list[dict]: ...
    # solve_batch_arrays: arrays of the same per sample (status codes, boxes, time_s, solutions,
    # box, position, reason, injective, fit (N, 3f), pose_box (N, 6, 2))
    def solve_batch_arrays(
        self, lengths: NDArray[np.float64], regions: NDArray[np.float64], params: SolverParams, threads: int = 1
    ) -> dict: ...

# ---- one pose at a time (cdprkit/cpp/include/cdprkit/pose_solver.hpp) ----

# PoseSolver.solve / Tracker.solve: an instance of the class given to set_result_type
# (cdprkit.fk.results.Result) with every field set (status, method, position, rotation,
# position_box, boxes, iterations, time_s, max_residual, reason, solutions, proofs, region,
# residuals, worst_cable, angle_box, injective, tolerance).
PoseState = Any

class PoseSolver:
    def __init__(
        self,
        model: IntervalModel,
        network: Network,
        platform: NDArray[np.float64],
        bound: NDArray[np.float64],
        workspace: NDArray[np.float64],
        widening: float = 4.0,
        cells: tuple[NDArray[np.float64], NDArray[np.float64], list[int], NDArray[np.float64]] | None = None,
    ) -> None: ...
    def solve(self, lengths: NDArray[np.float64], params: SolverParams) -> PoseState: ...

class Tracker:
    def __init__(self, solver: PoseSolver, max_speed: float, max_angular_speed: float, predict: bool = True) -> None: ...
    def solve(self, lengths: NDArray[np.float64], t: float, params: SolverParams) -> PoseState: ...
    def reset(self) -> None: ...
    @property
    def tracked(self) -> int: ...
    @property
    def fallbacks(self) -> int: ...
    @property
    def at_once(self) -> int: ...

# ---- test-only hooks: the submodule _testing (cdprkit/cpp/bindings_testing.cpp) ----

class _Testing(types.ModuleType):
    def interval_op(self, op: str, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def midrad_product(self, Y: NDArray[np.float64], M: NDArray[np.float64], kernel: str = "auto") -> NDArray[np.float64]: ...
    def midrad_times_vector(self, A: NDArray[np.float64], v: NDArray[np.float64], kernel: str = "auto") -> NDArray[np.float64]: ...
    def equations(self, model: IntervalModel, box: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def equations_at(self, model: IntervalModel, x: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def jacobian(self, model: IntervalModel, box: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def orientation(self, model: IntervalModel, box: NDArray[np.float64]) -> tuple[float, float]: ...
    def targets(self, model: IntervalModel, lengths: NDArray[np.float64], tolerance: float) -> NDArray[np.float64]: ...
    def position_enclosure(self, model: IntervalModel, box: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def contract(
        self,
        model: IntervalModel,
        contractor: str,
        lengths: NDArray[np.float64],
        tolerance: float,
        box: NDArray[np.float64],
        ratio: float = 0.25,
    ) -> NDArray[np.float64]: ...
    def krawczyk(
        self, model: IntervalModel, lengths: NDArray[np.float64], tolerance: float, box: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], bool, list[int]]: ...
    def injective(self, model: IntervalModel, box: NDArray[np.float64], point: NDArray[np.float64]) -> bool: ...
    def comparison_positive(
        self, Am: NDArray[np.float64], Ar: NDArray[np.float64], u: NDArray[np.float64]
    ) -> bool: ...
    def h_matrix(self, A: NDArray[np.float64]) -> bool: ...
    def subsystem_injective(
        self, model: IntervalModel, lengths: NDArray[np.float64], tolerance: float, box: NDArray[np.float64],
        point: NDArray[np.float64],
    ) -> tuple[bool, list[int]]: ...
    def chebyshev_step(
        self, r: NDArray[np.float64], A: NDArray[np.float64]
    ) -> tuple[bool, NDArray[np.float64], float]: ...
    def summarize_proofs(
        self, model: IntervalModel, region: NDArray[np.float64], kinds: list[str],
        domains: list[NDArray[np.float64]], boxes: list[NDArray[np.float64]],
    ) -> tuple[str, str, int]: ...

_testing: _Testing
