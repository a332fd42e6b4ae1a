"""Explicit Runge-Kutta methods, chosen by name: fixed steps, and one embedded pair with
step-size control.

A method is a class with its Butcher tableau as class attributes (as in
``scipy.integrate._ivp``); the compiled kernels execute any explicit fixed-step tableau.
Adding a fixed-step method is adding a class and one line in :data:`METHODS`.  The
error-controlled pair (:class:`BS23`, ``adaptive = True``) runs on its own loop,
:mod:`sidt.engine.adaptive`.

How the past is read
--------------------
Delayed values ``x(t + c h - d)`` between grid points come from interpolation of the
stored trajectory: linear for methods of order <= 2 (the buffer stores states only), cubic
Hermite with the stored derivatives (the first stage of each step) for higher orders.  The
interpolation error, O(h^2) and O(h^4), matches the method's order, so the global order is
kept when the solution is smooth on each step — which holds when ``d`` is a multiple of
``h`` (the breaking points ``0, d, 2d, ...`` then fall on the grid).  Otherwise expect
order 2 at best from the derivative jumps at breaking points.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .errors import ConfigError

__all__ = ["RungeKutta", "Euler", "Heun", "RK4", "BS23", "METHODS", "get_method"]


class RungeKutta:
    """Base class of explicit Runge-Kutta tableaus.

    Attributes
    ----------
    name : str
        Registry name.
    order : int
        Classical order.
    A, b, c : numpy.ndarray
        Butcher tableau (``A`` strictly lower triangular, ``c[0] == 0``).
    """

    name: ClassVar[str]
    order: ClassVar[int]
    #: whether the method controls its step size (an embedded pair: :class:`BS23`)
    adaptive: ClassVar[bool] = False
    A: ClassVar[np.ndarray]
    b: ClassVar[np.ndarray]
    c: ClassVar[np.ndarray]

    @classmethod
    def hermite(cls) -> bool:
        """Whether the past is read by cubic Hermite (True) or linear (False) interpolation."""
        return cls.order > 2


class Euler(RungeKutta):
    """Forward Euler, order 1."""

    name = "euler"
    order = 1
    A = np.zeros((1, 1))
    b = np.array([1.0])
    c = np.array([0.0])


class Heun(RungeKutta):
    """Heun's method (explicit trapezoid), order 2."""

    name = "heun"
    order = 2
    A = np.array([[0.0, 0.0], [1.0, 0.0]])
    b = np.array([0.5, 0.5])
    c = np.array([0.0, 1.0])


class RK4(RungeKutta):
    """The classical fourth-order Runge-Kutta method."""

    name = "rk4"
    order = 4
    A = np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1.0, 0]])
    b = np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6])
    c = np.array([0.0, 0.5, 0.5, 1.0])


class BS23(RungeKutta):
    """Bogacki-Shampine 3(2) with step-size control (``scipy``'s ``RK23``, MATLAB's
    ``ode23``/``dde23``): the third-order solution is kept, the embedded second-order one
    estimates the local error, and the last stage is the next step's first (FSAL).

    ``b_err = b - b_low`` weights the stage derivatives of the error estimate.  It runs
    on :mod:`sidt.engine.adaptive` (the general kernel), where ``dt`` is the grid of saved
    states and final-window metrics and the first trial step, and ``solver.rtol`` /
    ``solver.atol`` bound the local error.
    """

    name = "bs23"
    order = 3
    adaptive = True
    A = np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.75, 0, 0], [2 / 9, 1 / 3, 4 / 9, 0]])
    b = np.array([2 / 9, 1 / 3, 4 / 9, 0.0])
    b_low = np.array([7 / 24, 1 / 4, 1 / 3, 1 / 8])
    b_err = b - b_low
    c = np.array([0.0, 0.5, 0.75, 1.0])


METHODS: dict[str, type[RungeKutta]] = {m.name: m for m in (Euler, Heun, RK4, BS23)}


def get_method(name: str) -> type[RungeKutta]:
    """Look up a method by name, raising a ConfigError that lists the valid names."""
    try:
        return METHODS[name]
    except KeyError:
        raise ConfigError(f"method must be one of {', '.join(METHODS)}; got {name!r}") from None
