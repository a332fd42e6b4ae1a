"""``gradient-consensus``: SIDT without the sign term.

Law (through the same feedback linearisation as SIDT, ``u_i = g_i^-1 (v_i - f_i)``, every
signal at the delayed time)::

    v_i = theta sum_j a_ij (y_j - y_i) - k0 grad phi_i(y_i)

the classic consensus + gradient flow (e.g. Nedic & Ozdaglar's continuous-time analogue).
With heterogeneous costs it converges only to a neighbourhood of x*: at d = 0 its fixed
point solves ``theta L x + k0 grad phi(x) = 0`` (for phi_i = a x^2 + b_i x:
``x = -k0 (theta L + 2 a k0 I)^-1 b``), which is not consensual.  It shows what the sign
term of SIDT buys.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .sidt import CONTROLLER_CODE

__all__ = ["GradientConsensus"]


@dataclass(frozen=True)
class GradientConsensus:
    """Gains of the gradient-consensus baseline.

    Parameters
    ----------
    theta : float
        Consensus gain (> 0).
    k0 : float
        Gradient gain (> 0).
    """

    theta: float = 0.1
    k0: float = 0.1

    name = "gradient-consensus"
    eps = 0.0
    switch = "sign"
    sigma = 1.0

    def __post_init__(self) -> None:
        for key in ("theta", "k0"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float, np.floating, np.integer)) and np.isfinite(v) and v > 0):
                raise ConfigError(f"controller.{key} must be a number > 0, got {v!r}")

    def params(self) -> np.ndarray:
        """The SIDT parameter vector with eps = 0 (the compiled SIDT law runs it)."""
        return np.array([CONTROLLER_CODE, self.theta, 0.0, self.k0, 1.0, 0.0])

    def to_dict(self) -> dict:
        """Serialisable description."""
        return {"kind": self.name, "theta": self.theta, "k0": self.k0}
