"""The exact (centralised) optimum ``x* = argmin_z sum_i phi_i(z)`` of problem (Cx).

Under the consensus constraint the problem reduces to minimising ``Phi(z) = sum_i phi_i(z)``
over a single ``z in R^m``:

* m = 1: ``Phi`` is scanned on a fine grid around the local minimisers (all nodes and grid
  points of a chunk in one call on small networks), and every local minimum and maximum of
  the scan is refined inside its grid cell: bisection on ``Phi'`` to the last floating-point
  bit where the derivative changes sign there, golden-section search on ``Phi`` otherwise.
  The smallest minimum is x*.  (No scipy here: importing scipy.optimize would cost a warm
  ``sidt run`` a third of a second.)
* m > 1: scipy's BFGS (with the exact gradient) from a seeded multi-start set (Sobol points
  in a box around the local minimisers, plus their mean).

Every stationary point found is reported, so a nonconvex problem's other critical points
are visible (the P-L property says every stationary point of Phi is a global minimiser).
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..costs import Costs
from ..errors import ConfigError

__all__ = ["Optimum", "find_optimum"]


@dataclass(frozen=True)
class Optimum:
    """Result of :func:`find_optimum`.

    Attributes
    ----------
    x_star : ndarray (m,)
        The global minimiser found.
    phi_star : float
        ``Phi(x_star)``.
    minima : list of ndarray
        Every distinct local minimiser found (including x_star), sorted by cost.
    stationary : list of ndarray
        Every distinct stationary point found (minima, maxima, saddles).
    grad_norm : float
        ``||grad Phi(x_star)||`` (should be ~0).
    method : str
        How it was computed.
    """

    x_star: np.ndarray
    phi_star: float
    minima: list = field(default_factory=list)
    stationary: list = field(default_factory=list)
    grad_norm: float = 0.0
    method: str = ""


def _local_minimisers(costs: Costs) -> np.ndarray:
    if costs.builtin:
        closed = _closed_form_minimisers(costs)
        if closed is not None:
            return closed
    from scipy import optimize

    pts = []
    for i in range(costs.n):

        def fun(z, i=i):
            return costs.node_value(i, z)

        def jac(z, i=i):
            return costs.node_gradient(i, z)

        res = optimize.minimize(fun, np.zeros(costs.dim), jac=jac, method="BFGS")
        pts.append(res.x)
    return np.array(pts)


def _closed_form_minimisers(costs: Costs) -> np.ndarray | None:
    """Each node's own minimiser for the built-in families (vectorised; None if a node's
    family has none in closed form)."""
    p, m = costs.params, costs.dim
    code = p[:, 0]
    if np.all(code == 0.0) and np.all(p[:, 1] > 0):      # a ||x||^2 + b.x + c
        return -p[:, 3:3 + m] / (2.0 * p[:, 1:2])
    if np.all(code == 1.0) and np.all(p[:, 1] >= 0):     # ||x - c||^2 + a sin^2: min at c
        return p[:, 2:2 + m].copy()
    if np.all(code == 2.0):                              # 1/2 x^T Q x + b.x + c
        Q = p[:, 2 + m:].reshape(-1, m, m)
        if np.all(np.linalg.eigvalsh(Q) > 0):
            return -np.linalg.solve(Q, p[:, 2:2 + m][..., None])[..., 0]
    return None


def _dedupe(points: list[np.ndarray], tol: float) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for p in points:
        if all(np.linalg.norm(p - q) > tol for q in out):
            out.append(p)
    return out


def _quiet(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Run ``fn`` without scipy's and numpy's floating-point warnings: the search probes
    costs far from their minima, where an unbounded cost overflows on purpose, and reports
    what it found (or a one-line error) itself."""

    @functools.wraps(fn)
    def quiet(*args: Any, **kwargs: Any) -> Any:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            return fn(*args, **kwargs)

    return quiet


@_quiet
def find_optimum(costs: Costs, *, n_starts: int = 64, seed: int = 0, margin: float = 10.0,
                 grid: int = 20001) -> Optimum:
    """Compute the consensus optimum of ``sum_i phi_i`` (see module docstring).

    Parameters
    ----------
    costs : Costs
        The local costs.
    n_starts : int
        Multi-start points for m > 1.
    seed : int
        Seed of the multi-start set.
    margin : float
        Half-width added around the hull of the local minimisers to form the search box.
    grid : int
        Scan resolution for m = 1.
    """
    m = costs.dim
    fun = costs.total
    jac = costs.total_gradient
    local = _local_minimisers(costs)
    lo = local.min(axis=0) - margin
    hi = local.max(axis=0) + margin
    candidates: list[np.ndarray] = []
    stationary: list[np.ndarray] = []
    if m == 1:
        if not (np.isfinite(lo[0]) and np.isfinite(hi[0])):
            raise ConfigError("some node's cost has no finite minimiser; are the costs bounded "
                              "below?")
        zs = np.linspace(lo[0], hi[0], grid)
        idx_min, idx_max = _scan_extrema(_scan(costs, zs))

        def phi(z: float) -> float:
            return fun(np.array([z]))

        def dphi(z: float) -> float:
            return float(jac(np.array([z]))[0])

        for a, b in idx_min:
            candidates.append(np.array([_cell_extremum(phi, dphi, zs[a], zs[b], 1.0)]))
        for a, b in idx_max:
            stationary.append(np.array([_cell_extremum(phi, dphi, zs[a], zs[b], -1.0)]))
        method = (f"grid scan ({grid} points on [{lo[0]:g}, {hi[0]:g}]) + bisection on Phi' "
                  "(golden section where Phi' does not change sign)")
    else:
        from scipy import optimize
        from scipy.stats import qmc  # (scipy.stats takes ~1 s to import: only here)

        sampler = qmc.Sobol(d=m, seed=seed)
        starts = qmc.scale(sampler.random(n_starts), lo, hi)
        starts = np.vstack([starts, local.mean(axis=0)[None, :]])
        for z0 in starts:
            r = optimize.minimize(fun, z0, jac=jac, method="BFGS", options={"gtol": 1e-12})
            candidates.append(r.x)
        method = f"BFGS multi-start ({len(starts)} Sobol starts in the box [{lo}, {hi}])"
    if not candidates:
        raise ConfigError("no minimiser of sum_i phi_i found; are the costs bounded below?")
    candidates = _dedupe(candidates, 1e-6)
    candidates.sort(key=lambda z: fun(z))
    best = candidates[0]
    stationary = _dedupe(candidates + stationary, 1e-6)
    return Optimum(
        x_star=np.asarray(best, float),
        phi_star=float(fun(best)),
        minima=candidates,
        stationary=stationary,
        grad_norm=float(np.linalg.norm(jac(best))),
        method=method,
    )


_SCAN_ROWS = 1 << 15  # node-point evaluations per vectorised chunk of the m = 1 scan
_SCAN_NODES = 64      # from this many nodes on, one Costs.total call per grid point is faster


def _scan(costs: Costs, zs: np.ndarray) -> np.ndarray:
    """``Phi(z) = sum_i phi_i(z)`` at every grid point ``z`` (m = 1), summed over the nodes
    in node order.  Small networks evaluate many grid points per call (the per-call cost
    dominates there); large ones call :meth:`Costs.total` per point (the evaluations
    dominate, and copying the parameter rows would add to them)."""
    n = costs.n
    if n >= _SCAN_NODES:
        return np.array([costs.total(np.array([z])) for z in zs])
    per = max(1, _SCAN_ROWS // n)
    vals = np.empty(zs.size)
    for start in range(0, zs.size, per):
        chunk = zs[start:start + per]
        x = np.repeat(chunk, n)[:, None]
        params = np.ascontiguousarray(np.tile(costs.params, (chunk.size, 1)))
        out = np.empty(x.shape[0])
        costs.value(x, params, out)
        vals[start:start + chunk.size] = out.reshape(chunk.size, n).sum(axis=1)
    return vals


def _scan_extrema(vals: np.ndarray) -> tuple[list, list]:
    """The grid cells ``(a, b)`` (indices into the scan) around each interior local minimum
    and each finite interior local maximum of the scanned values.

    A run of equal values (a plateau, or values that overflowed to inf) counts once: the
    cell spans the whole run and one point on either side.  So a flat or overflowing
    ``Phi`` gives a handful of cells, not one per grid point; NaN counts as +inf.
    """
    v = np.where(np.isnan(vals), np.inf, vals)
    starts = np.flatnonzero(np.r_[True, v[1:] != v[:-1]])
    ends = np.r_[starts[1:], v.size] - 1
    run = v[starts]
    if not np.isfinite(run).any():
        raise ConfigError("sum_i phi_i is not finite anywhere on the search box (the costs "
                          "overflow); check the costs' parameters")
    if run.size == 1:
        raise ConfigError("sum_i phi_i is constant on the search box: it has no unique "
                          "minimiser; check the costs' parameters")
    inner = slice(1, run.size - 1)
    lower = (run[inner] < run[:-2]) & (run[inner] < run[2:])
    upper = (run[inner] > run[:-2]) & (run[inner] > run[2:]) & np.isfinite(run[inner])
    cells = list(zip(starts[inner] - 1, ends[inner] + 1))
    return ([c for c, keep in zip(cells, lower) if keep],
            [c for c, keep in zip(cells, upper) if keep])


_GOLDEN = 0.5 * (3.0 - 5.0 ** 0.5)


def _cell_extremum(phi: Callable[[float], float], dphi: Callable[[float], float], a: float,
                   b: float, sense: float) -> float:
    """The minimiser (``sense = 1``) or maximiser (``sense = -1``) of ``phi`` in the grid cell
    ``[a, b]`` around a scan extremum: the root of ``sense * phi'`` by bisection, to the last
    representable bit, where it changes sign from - to + on the cell; otherwise golden-section
    search on ``sense * phi`` to a relative width of 1e-13."""
    ga, gb = sense * dphi(a), sense * dphi(b)
    if ga < 0.0 < gb:
        while True:
            mid = 0.5 * (a + b)
            if not a < mid < b:
                break
            g = sense * dphi(mid)
            if g < 0.0:
                a = mid
            elif g > 0.0:
                b = mid
            else:
                return mid
        return a if abs(dphi(a)) <= abs(dphi(b)) else b
    c = a + _GOLDEN * (b - a)
    d = b - _GOLDEN * (b - a)
    fc, fd = sense * phi(c), sense * phi(d)
    while b - a > 1e-13 * max(1.0, abs(a), abs(b)):
        if fc <= fd:
            b, d, fd = d, c, fc
            c = a + _GOLDEN * (b - a)
            fc = sense * phi(c)
        else:
            a, c, fc = c, d, fd
            d = b - _GOLDEN * (b - a)
            fd = sense * phi(d)
    return 0.5 * (a + b)
