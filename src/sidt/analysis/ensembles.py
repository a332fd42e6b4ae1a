"""Ensembles of initial histories in the ball ``B_r(x*)`` of Definition 2.

The ball is taken in the sup norm over ``s in [-d, 0]``, per node:
``sup_s ||x_i(s) - x*|| <= r`` for every node i.  An ensemble mixes

* the extreme points that matter for consensus under the sign term:
  all nodes at ``x* + r e``, all at ``x* - r e``, alternating signs, and a linear spread
  from ``-r`` to ``+r`` across the nodes (the paper's initial pattern), with ``e`` the unit
  vector ``(1, ..., 1)/sqrt(m)``;
* seeded random constant histories (each node uniform in the ball);
* seeded random time-varying histories ``x*(s) = x* + r (a_i + b_i sin(w_i s + p_i))``
  with ``||a_i|| + ||b_i|| <= 1`` (so they stay in the ball);
* any histories the user adds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .. import checks
from ..errors import ConfigError
from ..history import History

__all__ = ["LabelledHistory", "ball_histories"]


@dataclass(frozen=True)
class LabelledHistory:
    """A history with a short label saying where in the ball it comes from."""

    label: str
    history: History


def _unit(m: int) -> np.ndarray:
    return np.ones(m) / np.sqrt(m)


def _random_in_ball(rng: np.random.Generator, n: int, m: int) -> np.ndarray:
    """n points uniform in the unit Euclidean ball of R^m."""
    v = rng.normal(size=(n, m))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    return v * rng.random((n, 1)) ** (1.0 / m)


def ball_histories(x_star: np.ndarray, n: int, radius: float, *, n_random: int = 16,
                   seed: int = 0, extremes: bool = True, time_varying_fraction: float = 0.25,
                   extra: Sequence[LabelledHistory] = ()) -> list[LabelledHistory]:
    """Initial histories in ``B_radius(x_star)`` for an ``n``-node problem.

    Parameters
    ----------
    x_star : ndarray (m,)
        Centre of the ball (the optimum).
    n : int
        Number of nodes.
    radius : float
        Ball radius r > 0.
    n_random : int
        Number of random histories (seeded).
    seed : int
        Seed of the random histories.
    extremes : bool
        Include the four extreme patterns (listed first).
    time_varying_fraction : float
        Fraction of the random histories that vary in time (the rest are constant).
    extra : sequence of LabelledHistory
        User histories appended as given.
    """
    radius = checks.real(radius, "radius", positive=True)
    n_random = checks.integer(n_random, "n_random", minimum=0)
    seed = checks.integer(seed, "seed", minimum=0)
    checks.fits(8.0 * 64 * (n_random + 4) * n * np.size(x_star),
                f"{n_random} random histories of {n} nodes", "use fewer histories")
    xs = np.asarray(x_star, dtype=float).reshape(-1)
    m = xs.size
    e = _unit(m)
    out: list[LabelledHistory] = []
    if extremes:
        signs = {
            "all +r": np.ones(n),
            "all -r": -np.ones(n),
            "alternating": np.where(np.arange(n) % 2 == 0, 1.0, -1.0),
            "spread -r..r": np.linspace(-1.0, 1.0, n),
        }
        for label, sg in signs.items():
            out.append(LabelledHistory(label, History.constant(xs + radius * sg[:, None] * e)))
    rng = np.random.default_rng(seed)
    n_tv = int(round(n_random * time_varying_fraction))
    for k in range(n_random - n_tv):
        pts = xs + radius * _random_in_ball(rng, n, m)
        out.append(LabelledHistory(f"random constant #{k}", History.constant(pts)))
    for k in range(n_tv):
        a = _random_in_ball(rng, n, m)
        room = 1.0 - np.linalg.norm(a, axis=1, keepdims=True)
        b = _random_in_ball(rng, n, m) * room
        w = rng.uniform(1.0, 30.0, size=(n, 1))
        ph = rng.uniform(0, 2 * np.pi, size=(n, 1))

        def fn(s, a=a, b=b, w=w, ph=ph):
            return xs + radius * (a + b * np.sin(w * s + ph))

        def dfn(s, b=b, w=w, ph=ph):
            return radius * b * w * np.cos(w * s + ph)

        out.append(LabelledHistory(f"random time-varying #{k}", History.from_function(fn, dfn)))
    out.extend(extra)
    return out
