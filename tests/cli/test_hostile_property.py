"""Random TOML values in every scenario field (issue 27): only sidt errors escape, and
nothing hangs.

Each example takes the small scenario of ``test_hostile.BASE``, puts a random TOML value
(strings, booleans, huge and non-finite numbers, lists, tables) into one field, builds the
Problem and, when it builds and its horizon is short, simulates it.
"""

from __future__ import annotations

import time
import tomllib

from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import sidt
from sidt.config import problem_from_dict

from .test_hostile import BASE

#: every field of the scenario format, by section ("" is the top level)
FIELDS = [
    ("", "name"), ("", "description"),
    ("network", "laplacian"), ("network", "n"), ("network", "edges"), ("network", "adjacency"),
    ("network", "topology"),
    ("plant", "kind"), ("plant", "coefficient"), ("plant", "a"), ("plant", "b"),
    ("costs", "kind"), ("costs", "dim"), ("costs", "a"), ("costs", "b"), ("costs", "c"),
    ("costs", "Q"),
    ("controller", "kind"), ("controller", "theta"), ("controller", "eps"), ("controller", "k0"),
    ("controller", "switch"), ("controller", "sigma"),
    ("delay", "value"), ("delay", "kind"), ("delay", "d0"), ("delay", "amplitude"),
    ("delay", "omega"), ("delay", "actuator"), ("delay", "edge"), ("delay", "seed"),
    ("delay", "period"), ("delay", "jitter"),
    ("history", "kind"), ("history", "value"), ("history", "times"), ("history", "values"),
    ("history", "input"),
    ("simulation", "t_end"), ("simulation", "final_window"), ("simulation", "method"),
    ("simulation", "dt"), ("simulation", "save_dt"), ("simulation", "blowup"),
    ("simulation", "kinks"),
]

_SCALARS = st.one_of(
    st.text(max_size=6),
    st.booleans(),
    st.integers(min_value=-(2 ** 63), max_value=2 ** 63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 3, 0.5, 1e308, -1e308, 1e-300, 2 ** 62]),
)
VALUES = st.recursive(
    _SCALARS,
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(st.sampled_from(["a", "value", "kind", "x"]), inner,
                                            max_size=2)),
    max_leaves=6)

#: simulate a Problem that builds only when it is this short (steps of dt)
MAX_STEPS = 20_000


def _base() -> dict:
    return tomllib.loads(BASE)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(field=st.sampled_from(FIELDS), value=VALUES)
@example(field=("costs", "c"), value=1e308)  # (found: Phi overflowed at every grid point)
def test_random_field_values_raise_only_sidt_errors(field, value):
    data = _base()
    section, key = field
    (data if not section else data.setdefault(section, {}))[key] = value
    if section == "network" and key in ("edges", "n"):
        data["network"].pop("laplacian", None)
        data["network"].setdefault("n", 3)
    t0 = time.perf_counter()
    try:
        problem = problem_from_dict(data)
        steps = problem.t_end / problem.solver.dt
        quick = (problem.delay_model is None and not problem.hetero
                 and problem.solver.kinks == "step")
        if quick and (steps <= MAX_STEPS or steps > 1e15):
            sidt.simulate(problem)
    except sidt.SidtError as exc:
        assert "\n" not in " ".join(str(exc).split())
    # a short run takes milliseconds; the bound leaves room for compiling a kernel loop
    # once in a fresh install (~90 s at most, README) but catches a hang
    assert time.perf_counter() - t0 < 240, "an example took over four minutes"


SWEEP_KEYS = [("sweep", "seed"), ("sweep", "combine"), ("sweep", "trajectory_every"),
              ("sweep", "name"), ("base", "t_end"), ("base", "delay"), ("base", "dt"),
              ("base", "switch"), ("base", "history"), ("base", "radius"), ("axes", "delay"),
              ("axes", "k0"), ("axes", "history"), ("axes", "radius"), ("axes", "method")]


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(field=st.sampled_from(SWEEP_KEYS), value=VALUES)
@example(field=("base", "delay"), value=1.797693134862316e+305)  # (found: delay_steps' int())
def test_random_sweep_values_raise_only_sidt_errors(field, value):
    from sidt.sweep import parse_sweep

    data = {"sweep": {"scenario": "paper-convex"},
            "base": {"t_end": 0.02, "final_window": 0.01}, "axes": {"theta": [0.1, 0.2]}}
    data.setdefault(field[0], {})[field[1]] = value
    t0 = time.perf_counter()
    try:
        parse_sweep(data)
    except sidt.SidtError as exc:
        assert str(exc)
    assert time.perf_counter() - t0 < 60, "a sweep file took over a minute to plan"
