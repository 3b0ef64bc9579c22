import numpy as np
from numpy.typing import NDArray

def inverse_kinematics(
    anchors: NDArray[np.float64],
    platform: NDArray[np.float64],
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
) -> NDArray[np.float64]: ...

# ---- interval core (cdprkit/cpp/include/cdprkit/*.hpp, cdprkit/cpp/src/solver.cpp) ----

def interval_op(op: str, a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]: ...
def midrad_product(Y: NDArray[np.float64], M: NDArray[np.float64], kernel: str = "auto") -> NDArray[np.float64]: ...
def midrad_times_vector(A: NDArray[np.float64], v: NDArray[np.float64], kernel: str = "auto") -> NDArray[np.float64]: ...

STATUS_NAMES: tuple[str, str, str, str, str]

class Network:
    def __init__(
        self,
        inputs: int,
        outputs: int,
        groups: int,
        squared: bool,
        activation: str,
        widths: list[int],
        weights: list[NDArray[np.float64]],
        biases: list[NDArray[np.float64]],
        low: NDArray[np.float64],
        high: NDArray[np.float64],
        mean: NDArray[np.float64],
        std: NDArray[np.float64],
        parent: list[NDArray[np.int64]],
        last: list[NDArray[np.int64]],
        skip: NDArray[np.float64],
        residual_scale: NDArray[np.float64],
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
    def equations(self, box: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def equations_at(self, x: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def jacobian(self, box: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def orientation(self, box: NDArray[np.float64]) -> tuple[float, float]: ...
    def targets(self, lengths: NDArray[np.float64], tolerance: float) -> NDArray[np.float64]: ...
    def pose_region_box(
        self,
        position_min: NDArray[np.float64],
        position_max: NDArray[np.float64],
        angles_min: NDArray[np.float64],
        angles_max: NDArray[np.float64],
        split: int = 4,
    ) -> NDArray[np.float64]: ...
    def position_enclosure(self, box: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def contract(
        self, contractor: str, lengths: NDArray[np.float64], tolerance: float, box: NDArray[np.float64], ratio: float = 0.25
    ) -> NDArray[np.float64]: ...
    def krawczyk(
        self, lengths: NDArray[np.float64], tolerance: float, box: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], bool, list[int]]: ...
    def injective(self, box: NDArray[np.float64], point: NDArray[np.float64]) -> bool: ...
    def solve(self, lengths: NDArray[np.float64], region: NDArray[np.float64], options: dict = ...) -> dict: ...
    def solve_batch(
        self, lengths: NDArray[np.float64], regions: NDArray[np.float64], options: dict = ..., threads: int = 1
    ) -> list[dict]: ...
    def solve_batch_arrays(
        self, lengths: NDArray[np.float64], regions: NDArray[np.float64], options: dict = ..., threads: int = 1
    ) -> dict: ...
