import numpy as np
from numpy.typing import NDArray

def inverse_kinematics(
    anchors: NDArray[np.float64],
    platform: NDArray[np.float64],
    positions: NDArray[np.float64],
    rotations: NDArray[np.float64],
) -> NDArray[np.float64]: ...
