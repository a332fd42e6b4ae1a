"""The controller protocol: what a controller declares, in one place.

A controller is a frozen dataclass built by the :func:`controller` decorator from its
:class:`Declaration`:

* its gains (:class:`Gain`: name, default, validation, unit, and the bounds and scale a
  gain search starts from);
* its parameter layout: the vector the compiled law reads (``params()``), the law's
  identity (:class:`Law`) first, then gains (a choice gain as the index of its value) or
  constants;
* its controller-state dimension (PI's integral state ``z``: one per state component);
* the delays it supports (per-node / per-edge delays, delay models, off-grid delays);
* the derivatives of the costs it needs (the gradient, the Hessian).

Everything else reads the declaration: :func:`sidt.controllers.make` and the scenario
reader (the gain names and their checks), :meth:`sidt.Problem.with_` and the sweep axes
(the gain names of every registered controller), :func:`sidt.simulate` (state dimension,
delay support, derivatives) and the kernels' ``supports`` (the law's identity).  A new
controller is one module with its declaration and compiled law plus one registry line in
:mod:`sidt.controllers`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, ClassVar

import numpy as np

from ..errors import ConfigError

__all__ = ["Gain", "Law", "Declaration", "controller"]


@dataclass(frozen=True, eq=False)
class Law:
    """The identity of a compiled control law.

    The kernels know a law by this object (``law is SIDT_LAW``), never by comparing
    numbers; ``code`` is only the first entry of the parameter vector the compiled code
    dispatches on (the kernels' ABI).

    A law can also be another law with some of its terms replaced (:meth:`variant`): it
    then has that law's ``code`` and structure, ``base`` is that law, and every kernel that
    runs the base law runs it, with the loops composed with the new terms
    (:mod:`sidt.engine.compose`).
    """

    name: str
    code: float
    base: "Law | None" = None
    terms: tuple = ()
    tag: str = ""

    def variant(self, name: str, terms: dict) -> "Law":
        """This law with the compiled term functions ``terms`` (keys: the functions of
        this law's module that the loops call, for example
        :func:`sidt.controllers.sidt.switch_share`) replaced by others of the same
        signature (numba-compiled).

        Returns
        -------
        Law
            The variant: its identity for the kernels' ``supports``; the cache tag of its
            composed loops digests the new terms' source.
        """
        from ..engine.compose import code_tag

        root = self.base or self
        merged = dict(self.terms)
        for old, new in terms.items():
            if not (hasattr(old, "py_func") and hasattr(new, "py_func")):
                raise ConfigError(f"law {name!r}: terms map compiled functions of law "
                                  f"{root.name!r} to compiled functions (numba.njit)")
            merged[old] = new
        pairs = tuple(merged.items())
        return Law(name, root.code, root, pairs, code_tag(*(new for _, new in pairs)))

    @property
    def root(self) -> "Law":
        """The law whose compiled loops this one runs (itself, or the base of a variant)."""
        return self.base or self


@dataclass(frozen=True)
class Gain:
    """One declared gain of a controller.

    Parameters
    ----------
    name : str
        Field name (``controller.<name>`` in scenario files, sweep axes and ``with_``).
    default : float or str
        Default value.
    doc : str
        One line: what the gain does.
    unit : str
        Physical unit (``"1/s"``, ``"-"`` for dimensionless).
    minimum : float, optional
        Lower bound of a numeric gain; ``strict`` says whether it is excluded.
    strict : bool
        ``value > minimum`` (True, default) or ``value >= minimum``.
    choices : tuple of str, optional
        The allowed values of a choice gain (then the gain is not numeric).
    scale : {"log", "linear"}
        How a gain search spaces its values.
    search : (float, float), optional
        Default bounds of a gain search.
    """

    name: str
    default: Any
    doc: str
    unit: str = "-"
    minimum: float | None = 0.0
    strict: bool = True
    choices: tuple[str, ...] | None = None
    scale: str = "log"
    search: tuple[float, float] | None = None

    @property
    def numeric(self) -> bool:
        """Whether the gain is a number (else a choice among strings)."""
        return self.choices is None

    def check(self, value: Any) -> Any:
        """The validated value (a float, or one of ``choices``); raises ConfigError naming
        ``controller.<name>`` and what is allowed."""
        field = f"controller.{self.name}"
        if not self.numeric:
            if not isinstance(value, str) or value not in self.choices:
                raise ConfigError(f"{field} must be one of {', '.join(self.choices)}; got {value!r}")
            return value
        if isinstance(value, (bool, np.bool_)) or not isinstance(
                value, (int, float, np.integer, np.floating)):
            raise ConfigError(f"{field} must be a number, got {value!r} ({type(value).__name__})")
        v = float(value)
        if not np.isfinite(v):
            raise ConfigError(f"{field} must be a finite number, got {value!r}")
        if self.minimum is not None and (v <= self.minimum if self.strict else v < self.minimum):
            raise ConfigError(f"{field} must be {'>' if self.strict else '>='} {self.minimum:g}, "
                              f"got {v:g}")
        return value if isinstance(value, float) else v


@dataclass(frozen=True)
class Declaration:
    """What a controller declares (see the module docstring).

    Parameters
    ----------
    name : str
        Registry name (``[controller] kind``, ``sidt compare --controllers``).
    law : Law
        The compiled law that runs it.
    gains : tuple of Gain
        Its gains, in the order of the dataclass fields.
    layout : tuple of (str or float)
        Parameter vector after the law's code: gain names (a choice gain gives the index
        of its value) or constants.
    states_per_dim : int
        Controller states per node and state component (PI's ``z``: 1; stateless: 0).
    per_node_delays : bool
        Whether per-node actuator / per-edge communication delays are supported.
    delay_models : bool
        Whether time-varying and sampled delays (:mod:`sidt.delays`) are supported.
    delay_on_grid : bool
        Whether a nonzero delay must be a multiple of dt.
    needs : tuple of str
        Cost derivatives the law evaluates: ``"grad"``, ``"hess"``.
    start_at_local_minimisers : bool
        Whether the law's invariant needs the local minimisers as initial state
        (``sidt compare`` starts it there).
    """

    name: str
    law: Law
    gains: tuple[Gain, ...]
    layout: tuple[str | float, ...]
    states_per_dim: int = 0
    per_node_delays: bool = True
    delay_models: bool = True
    delay_on_grid: bool = False
    needs: tuple[str, ...] = ("grad",)
    start_at_local_minimisers: bool = False

    def __post_init__(self) -> None:
        names = [g.name for g in self.gains]
        if len(set(names)) != len(names):
            raise ValueError(f"controller {self.name!r} declares a gain twice: {names}")
        bad = [x for x in self.layout if isinstance(x, str) and x not in names]
        if bad:
            raise ValueError(f"controller {self.name!r}: layout names undeclared gains {bad}")

    @property
    def gain_names(self) -> tuple[str, ...]:
        """The gains' names, in declaration order."""
        return tuple(g.name for g in self.gains)

    def gain(self, name: str) -> Gain:
        """The declared gain ``name``; ConfigError listing the valid ones otherwise."""
        for g in self.gains:
            if g.name == name:
                return g
        raise ConfigError(f"controller {self.name!r} has no gain {name!r}; valid: "
                          f"{', '.join(sorted(self.gain_names))}")


class _ControllerMethods:
    """The methods every declared controller has (mixed in by :func:`controller`)."""

    declaration: ClassVar[Declaration]

    def __post_init__(self) -> None:
        for g in self.declaration.gains:
            object.__setattr__(self, g.name, g.check(getattr(self, g.name)))
        self._check()

    def _check(self) -> None:
        """Checks across gains (override where a law needs them)."""

    def state_dim(self, m: int) -> int:
        """Controller states per node for state dimension ``m``."""
        return self.declaration.states_per_dim * int(m)

    def gains(self) -> dict[str, Any]:
        """The gains by name."""
        return {k: getattr(self, k) for k in self.declaration.gain_names}

    def params(self) -> np.ndarray:
        """The parameter vector the compiled law reads (the declared layout)."""
        d = self.declaration
        vals = [d.law.code]
        for item in d.layout:
            if isinstance(item, str):
                g = d.gain(item)
                v = getattr(self, item)
                vals.append(float(g.choices.index(v)) if not g.numeric else v)
            else:
                vals.append(float(item))
        return np.array(vals, dtype=float)

    def to_dict(self) -> dict[str, Any]:
        """The ``[controller]`` table of a scenario: ``kind`` and every gain."""
        return {"kind": self.name, **self.gains()}

    def with_gains(self, **gains: Any) -> Any:
        """A copy with some gains replaced (ConfigError for a gain it does not have)."""
        for k in gains:
            self.declaration.gain(k)
        return dataclasses.replace(self, **gains)


def controller(declaration: Declaration) -> Callable[[type], type]:
    """Class decorator: a frozen dataclass whose fields are ``declaration``'s gains.

    The class body holds only what is particular to the law (for example ``_check`` for
    conditions across gains, or constants other modules read).
    """

    def build(cls: type) -> type:
        ns = {k: v for k, v in cls.__dict__.items() if k not in ("__dict__", "__weakref__")}
        ns["__annotations__"] = {g.name: Any for g in declaration.gains}
        for g in declaration.gains:
            ns[g.name] = g.default
        ns["declaration"] = declaration
        ns["name"] = declaration.name  # the registry name (class and instances)
        ns["law"] = declaration.law    # the compiled law that runs it
        bases = tuple(b for b in cls.__bases__ if b is not object)
        if not any(issubclass(b, _ControllerMethods) for b in bases):
            bases = (*bases, _ControllerMethods)
        new = type(cls.__name__, bases, ns)
        new.__qualname__ = cls.__qualname__
        return dataclass(frozen=True)(new)

    return build
