"""The :class:`Problem`: everything that defines one closed-loop experiment.

A Problem is validated at construction and immutable; ``problem.with_(delay=0.05)`` returns
a modified copy.  It says *what* is simulated (network, plant, costs, controller, delay,
initial history, horizon) plus default solver options; :func:`sidt.simulate` decides how.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from .controllers import SIDT
from .costs import Costs
from .errors import ConfigError
from .history import History, as_history
from .integrators import get_method
from .network import Network
from . import checks
from .controllers.base import _ControllerMethods
from .plants import Plant
from ._serial import MAX_LISTED as _MAX_LISTED, compact as _compact, digest as _digest

if TYPE_CHECKING:  # (imported where used: analysis imports this module)
    from .analysis.optimum import Optimum

__all__ = ["Problem", "SolverOptions", "HISTORY_INPUTS"]

HISTORY_INPUTS = ("feedback", "zero")


KINK_MODES = ("step", "locate")
#: the fields of :class:`SolverOptions` (a scenario's ``[simulation]`` besides t_end and
#: final_window)
SOLVER_FIELDS = ("method", "dt", "save_dt", "blowup", "kinks", "rtol", "atol")


@dataclass(frozen=True)
class SolverOptions:
    """Fixed-step solver settings.

    Parameters
    ----------
    method : {"euler", "heun", "rk4"}
        Explicit Runge-Kutta method (default ``rk4``).
    dt : float
        Step size (default 1e-3).  A nonzero delay must be at least ``dt``.
    save_dt : float
        Interval between saved samples (default 0.01); rounded to a multiple of ``dt``.
    blowup : float
        A run stops as ``diverged`` when any ``|x_ik|`` exceeds this (default 1e6) or is
        not finite.
    kinks : {"step", "locate"}
        ``step`` (default): steps over the points where the SIDT law is not smooth.
        ``locate``: finds them in the stored past before each step (the boundary layer
        ``||x_j - x_i|| = sigma`` of sat, sign switches, gradient zeros for m = 1) and splits
        the step there, which restores the method's order through them (SIDT law,
        constant delays; see ``docs/accuracy.md``).
    rtol, atol : float
        Relative and absolute tolerances of the local error, for ``method = "bs23"`` only
        (defaults 1e-3 and 1e-6, as ``scipy.integrate.solve_ivp``); the fixed-step
        methods ignore them.
    """

    method: str = "rk4"
    dt: float = 1e-3
    save_dt: float = 0.01
    blowup: float = 1e6
    kinks: str = "step"
    rtol: float = 1e-3
    atol: float = 1e-6

    def __post_init__(self) -> None:
        get_method(checks.text(self.method, "solver.method"))
        checks.text(self.kinks, "solver.kinks", KINK_MODES)
        for key in ("dt", "save_dt", "blowup", "rtol", "atol"):
            checks.real(getattr(self, key), f"solver.{key}", positive=True)


@dataclass(frozen=True, eq=False)
class Problem:
    """One closed-loop experiment: NNS + SIDT controller + delay + initial history.

    Parameters
    ----------
    network : Network
        Communication graph (n nodes).
    plant : Plant
        Node dynamics ``x_i' = f_i(x_i) + g_i(x_i) u_i(t - d)``.
    costs : Costs
        Local costs ``phi_i`` (dimension m).
    controller : SIDT, GradientConsensus, PIConsensus, ZeroGradientSum or SIDTPredictor
        The distributed law and its gains (see :mod:`sidt.controllers`).
    delay : float
        Constant input delay ``d >= 0``.
    delay_model : sidt.delays.DelayModel, optional
        A time-varying or sampled-data delay (:mod:`sidt.delays`); when given it replaces
        ``delay``, which is then set to the model's ``d_max`` (for reporting).
    actuator_delays : array_like (n,), optional
        Heterogeneous delays: node i's input was computed ``d_i`` earlier (see
        :mod:`sidt.engine.hetero` for exactly which signals each delay acts on).
    edge_delays : float, array_like (n, n) or scipy sparse, optional
        Communication delay ``tau_ij`` of what node i receives from neighbour j (a scalar
        applies to every edge; a 1-D array gives one value per CSR entry of the network).  With either of these, ``delay`` and ``delay_model`` must be
        unset; the reported ``delay`` is the largest ``d_i + tau_ij``.
    history : History or array_like or callable
        Initial history on ``[-d, 0]``; ``x(0)`` is its value at 0.
    history_input : {"feedback", "zero"}
        What the actuator applies while ``t < d``: ``feedback`` (default, the paper's
        Definition 2) applies the feedback computed from the history, ``xi(x(t - d))``;
        ``zero`` keeps the actuator idle, ``u = 0``, until the first delayed sample arrives.
    t_end : float
        Horizon (default 60).
    final_window : float
        Length of the final window over which summary metrics are taken (default 10).
    name : str
        Scenario name.
    solver : SolverOptions
        Default solver settings (overridable in :func:`sidt.simulate`).
    """

    network: Network
    plant: Plant
    costs: Costs
    controller: SIDT = field(default_factory=SIDT)
    delay: float = 0.0
    delay_model: Any = None
    actuator_delays: Any = None
    edge_delays: Any = None
    history: Any = 0.0
    history_input: str = "feedback"
    t_end: float = 60.0
    final_window: float = 10.0
    name: str = "custom"
    description: str = ""
    solver: SolverOptions = field(default_factory=SolverOptions)

    def __post_init__(self) -> None:
        for key, kind, what in (("network", Network, "a sidt.Network"),
                                ("plant", Plant, "a plant from sidt.plants"),
                                ("costs", Costs, "costs from sidt.costs"),
                                ("controller", _ControllerMethods, "a controller from sidt.controllers"),
                                ("solver", SolverOptions, "a sidt.SolverOptions")):
            if not isinstance(getattr(self, key), kind):
                raise ConfigError(f"{key} must be {what}, got {type(getattr(self, key)).__name__}")
        n = self.network.n
        if self.plant.n != n:
            raise ConfigError(f"plant has parameters for {self.plant.n} nodes but the network has {n}")
        if self.costs.n != n:
            raise ConfigError(f"costs are given for {self.costs.n} nodes but the network has {n}")
        plant_dim = getattr(self.plant.expression, "dim", None)
        if plant_dim is not None and plant_dim != self.costs.dim:
            raise ConfigError(f"plant.f has {plant_dim} component(s) but the state has m = "
                              f"{self.costs.dim} (costs.dim); give one drift expression per "
                              "component")
        d = self.delay
        if not isinstance(d, (int, float, np.floating, np.integer)) or not np.isfinite(d) or d < 0:
            raise ConfigError(f"delay must be a finite number >= 0, got {d!r}")
        checks.text(self.history_input, "history_input", HISTORY_INPUTS)
        object.__setattr__(self, "t_end", checks.real(self.t_end, "t_end", positive=True))
        fw = checks.real(self.final_window, "final_window")
        object.__setattr__(self, "final_window", fw)
        checks.text(self.name, "name")
        checks.text(self.description, "description")
        if not (0 < self.final_window <= self.t_end):
            raise ConfigError(
                f"final_window must be in (0, t_end = {self.t_end:g}], got {self.final_window!r}"
            )
        object.__setattr__(self, "history", as_history(self.history))
        object.__setattr__(self, "delay", float(d))
        if self.actuator_delays is not None or self.edge_delays is not None:
            self._set_hetero()
        if self.delay_model is not None:
            from .delays import ConstantDelay, DelayModel

            if not isinstance(self.delay_model, DelayModel):
                raise ConfigError("delay_model must be a sidt.delays model (TimeVaryingDelay, "
                                  f"SampledDelay, ConstantDelay), got {type(self.delay_model).__name__}")
            if isinstance(self.delay_model, ConstantDelay):
                object.__setattr__(self, "delay", float(self.delay_model.value))
                object.__setattr__(self, "delay_model", None)
            else:
                object.__setattr__(self, "delay", float(self.delay_model.d_max))
        # shape check of the history now, not at run time
        self.history.initial_state(n, self.dim)

    def _set_hetero(self) -> None:
        import scipy.sparse as sp

        n = self.network.n
        nd = np.zeros(n) if self.actuator_delays is None else np.asarray(self.actuator_delays, float)
        if nd.ndim == 0:
            nd = np.full(n, float(nd))
        if nd.shape != (n,) or not np.all(np.isfinite(nd)) or np.any(nd < 0):
            raise ConfigError(f"actuator_delays must be {n} finite values >= 0 (one per node)")
        net = self.network
        rows = np.repeat(np.arange(n), np.diff(net.indptr))
        ed = self.edge_delays
        if ed is None:
            tau = np.zeros(net.indices.size)
        elif np.ndim(ed) == 0:
            tau = np.full(net.indices.size, float(ed))
        elif np.ndim(ed) == 1 and np.size(ed) == net.indices.size:
            tau = np.asarray(ed, float)  # already one value per CSR edge entry
        else:
            mat = sp.csr_matrix(ed) if not sp.issparse(ed) else sp.csr_matrix(ed)
            if mat.shape != (n, n):
                raise ConfigError(f"edge_delays must be a scalar or an ({n}, {n}) matrix, got {mat.shape}")
            tau = np.asarray(mat[rows, net.indices]).ravel()
        if not np.all(np.isfinite(tau)) or np.any(tau < 0):
            raise ConfigError("edge_delays must be finite and >= 0")
        worst = float(max(nd.max(), (nd[rows] + tau).max(initial=0.0)))
        if (self.delay not in (0.0, worst)) or self.delay_model is not None:
            raise ConfigError("actuator_delays / edge_delays replace the input delay: leave delay = 0 "
                              "and delay_model unset (an input delay d is actuator_delays = d)")
        object.__setattr__(self, "actuator_delays", nd)
        object.__setattr__(self, "edge_delays", tau)
        object.__setattr__(self, "delay", worst)

    @property
    def hetero(self) -> bool:
        """Whether per-node / per-edge delays are set."""
        return self.actuator_delays is not None

    @property
    def n(self) -> int:
        """Number of nodes."""
        return self.network.n

    @property
    def dim(self) -> int:
        """State dimension m."""
        return self.costs.dim

    @cached_property
    def optimum(self) -> Optimum:
        """The exact consensus optimum (computed once, with scipy, and shared by the
        copies :meth:`with_` makes without new costs)."""
        from .analysis.optimum import find_optimum

        source = self.__dict__.get("_optimum_source")
        return source.optimum if source is not None else find_optimum(self.costs)

    def with_(self, **changes: Any) -> "Problem":
        """A copy with some fields replaced.

        A controller's gains may be given by name (those its declaration lists, for
        example ``theta``, ``eps``, ``k0``, ``switch``, ``sigma`` for SIDT, ``alpha``,
        ``beta``, ``k0`` for pi-consensus: :func:`sidt.controllers.gain_names`), solver
        fields likewise (``method``, ``dt``, ``save_dt``, ``blowup``, ``kinks``, ``rtol``,
        ``atol``), and the
        named parameters of expression plants and costs as ``"plant.NAME"`` and
        ``"costs.NAME"`` (``p.with_(**{"costs.c": 2.0})``; a number or one per node).
        """
        from .controllers import gain_names

        for key in [k for k in changes if k.startswith(("plant.", "costs."))]:
            section, name = key.split(".", 1)
            model = changes.get(section, getattr(self, section))
            if model.expression is None:
                raise ConfigError(f"{key}: only expression models have named parameters (this "
                                  f"{section} is {model.name!r})")
            changes[section] = model.with_params({name: changes.pop(key)})

        ctrl = {k: changes.pop(k) for k in gain_names() if k in changes}
        solv = {k: changes.pop(k) for k in SOLVER_FIELDS if k in changes}
        if ctrl:
            changes["controller"] = changes.get("controller", self.controller).with_gains(**ctrl)
        if solv:
            changes["solver"] = dataclasses.replace(changes.get("solver", self.solver), **solv)
        valid = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(changes) - valid)
        if unknown:
            raise ConfigError(
                f"unknown Problem field(s) {', '.join(unknown)}; valid: {', '.join(sorted(valid))}"
            )
        new = dataclasses.replace(self, **changes)
        if "costs" not in changes:
            # the same costs, the same optimum: computed at most once for self and every
            # copy (a batch of 1000 histories made with with_ would otherwise compute it
            # 1000 times, ~65 ms each for the paper's 5 scalar costs)
            if "optimum" in self.__dict__:
                new.__dict__["optimum"] = self.optimum
            else:
                new.__dict__["_optimum_source"] = self
        return new

    def to_dict(self) -> dict[str, Any]:
        """The scenario: the tables of the scenario-file schema (:mod:`sidt.config`).

        :func:`sidt.config.problem_from_dict` reads it back into an equal problem, and a
        run of that problem gives the same bits.  Parts that a scenario file cannot hold
        are described instead, and reading them back raises :class:`ConfigError`: user
        callables (``custom`` plants and costs, function histories, a time-varying delay
        from a function) and lists longer than ``_MAX_LISTED`` entries (replaced by their
        length and digest).
        """
        net = self.network
        if net.n_edges > _MAX_LISTED:
            network: dict[str, Any] = {"n": net.n, "n_edges": net.n_edges,
                                       "sha256": _digest(net.indptr, net.indices, net.weights)}
        else:
            network = net.to_dict()
        return _compact({
            "name": self.name,
            "description": self.description,
            "network": network,
            "plant": dict(self.plant.spec),
            "costs": {**self.costs.spec, "dim": self.dim},
            "controller": self.controller.to_dict(),
            "delay": self._delay_table(),
            "history": {**self._history_table(), "input": self.history_input},
            "simulation": {"t_end": self.t_end, "final_window": self.final_window,
                           **dataclasses.asdict(self.solver)},
        })

    def _delay_table(self) -> dict[str, Any]:
        """The ``[delay]`` table of :meth:`to_dict`."""
        if self.hetero:
            net = self.network
            rows = np.repeat(np.arange(net.n), np.diff(net.indptr))
            return {"actuator": self.actuator_delays.tolist(),
                    "edge": [[i, j, t] for i, j, t in zip(rows.tolist(), net.indices.tolist(),
                                                          self.edge_delays.tolist())]}
        if self.delay_model is None:
            return {"value": self.delay}
        desc = dict(self.delay_model.describe())
        if desc.get("kind") in ("periodic", "sampled"):  # (d_max derived from the
            desc.pop("d_max")                            # parameters: not a key there)
        if desc.get("kind") == "sampled":
            desc["value"] = desc.pop("delay")
        return desc

    def _history_table(self) -> dict[str, Any]:
        """The ``[history]`` table of :meth:`to_dict` (without ``input``)."""
        h = self.history
        if h.kind == "constant":
            return {"kind": "constant", "value": np.asarray(h.value, float).tolist()}
        if h.kind == "samples":
            return {"kind": "samples", "times": h.times.tolist(), "values": h.samples.tolist()}
        return {"kind": "function", "repr": repr(h.fn)}
