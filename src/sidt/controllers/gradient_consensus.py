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

from .base import Declaration, Gain, controller
from .sidt import SIDT_LAW

__all__ = ["GradientConsensus"]


@controller(Declaration(
    "gradient-consensus", SIDT_LAW,
    (Gain("theta", 0.1, "consensus gain", "1/s", search=(1e-3, 10.0)),
     Gain("k0", 0.1, "gradient gain", "1/s", search=(1e-3, 10.0))),
    ("theta", 0.0, "k0", 1.0, 0.0)))
class GradientConsensus:
    """Gains of the gradient-consensus baseline: the SIDT law with ``eps = 0``.

    Parameters
    ----------
    theta : float
        Consensus gain (> 0).
    k0 : float
        Gradient gain (> 0).
    """

    # the SIDT law's other gains, as this controller fixes them
    eps = 0.0
    switch = "sign"
    sigma = 1.0
