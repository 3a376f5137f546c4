"""Node features every scene derives the same way from a displacement history
``(..., 3, N, D)`` of steps n-2, n-1, n."""
from __future__ import annotations

from collections.abc import Callable

import torch

from src.kinematics import acceleration, velocity

KINEMATIC_FEATURES = {
    "prev_displacement": 3,  # d(n-1), Eq. 5
    "displacement": 3,  # d(n), Eq. 5 (Vd) and Table A2
    "velocity": 3,  # (d(n) - d(n-1)) / dt: Baseline I (Table A1), cloth (Table A3)
    "prev_velocity": 3,  # (d(n-1) - d(n-2)) / dt: Table A1, plate (Table A2)
    "prev_acceleration": 3,  # second difference at n-1: Table A1, plate (Table A2)
}


def kinematic_features(history: torch.Tensor, dt: float) -> dict[str, Callable[[], torch.Tensor]]:
    """How to make each feature, for ``FixedGraph.selected`` to make those a model reads."""
    d2, d1, d0 = history.unbind(-3)
    return {
        "prev_displacement": lambda: d1,
        "displacement": lambda: d0,
        "velocity": lambda: velocity(d1, d0, dt),
        "prev_velocity": lambda: velocity(d2, d1, dt),
        "prev_acceleration": lambda: acceleration(d2, d1, d0, dt),
    }
