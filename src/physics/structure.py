"""What the time integrator needs from a discretised structure."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class Structure(Protocol):
    mass: np.ndarray  # (N, D) lumped mass per degree of freedom
    fixed: np.ndarray  # (N, D) True where the displacement is prescribed zero

    def initial_state(self, batch: int) -> Any: ...

    def internal_forces(self, displacement: np.ndarray, state: Any) -> tuple[np.ndarray, np.ndarray, Any]:
        """Nodal forces ``(B, N, D)``, per-element outputs ``(B, E, k)``, next state."""
        ...

    def strain_energy(self, state: Any) -> np.ndarray:
        """Recoverable elastic energy per trajectory ``(B,)``."""
        ...
