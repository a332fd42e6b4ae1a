"""The theorems' conditions, checked on the region a radius defines.

For a problem and a radius r (default: the largest distance of the initial history from x*)
the region is the box ``x* +- (r + margin)`` per component (every state the initial ball can
reach without leaving it), sampled on a seeded set of points.  Checked:

* ``eps >= 2 n`` (Theorems 1 and 2);
* Assumption 1: ``|g_i|`` bounded away from zero (min and max of |g_i| on the samples);
* Assumption 2: Lipschitz constant ``L_i`` of ``grad phi_i`` (the largest Hessian eigenvalue
  in absolute value, by central differences of the gradient, and secant ratios);
* Assumption 3: strong convexity modulus ``m_i`` (smallest Hessian eigenvalue: holds on the
  region iff > 0);
* Assumption 4: Polyak-Lojasiewicz constant ``mu_i = min (1/2 ||grad phi_i||^2) /
  (phi_i - phi_i^min)`` over the samples, where ``phi_i^min`` is node i's own minimum
  (the usual per-node P-L inequality; the paper writes ``phi_i(x_i^*)``).

Sampling can refute a condition but never prove a global one: a check that "holds" holds on
the samples of the region.  Theorem 1 needs Assumptions 1-3 and ``eps >= 2n``, Theorem 2
Assumptions 1, 2, 4 and ``eps >= 2n``; when a condition fails, the theorem says nothing
about this problem, and the report says so.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from .. import checks
from ..problem import Problem

__all__ = ["ConditionReport", "check_conditions"]


@dataclass(frozen=True)
class ConditionReport:
    """What :func:`check_conditions` found (every number per node where it applies)."""

    radius: float
    region: list
    n_samples: int
    eps: float | None
    eps_required: float
    eps_ok: bool
    g_min_abs: list
    g_max_abs: list
    assumption1: bool
    lipschitz: list
    assumption2: bool
    strong_convexity: list
    assumption3: bool
    pl_constant: list
    assumption4: bool
    theorem1_applies: bool
    theorem2_applies: bool
    stationary_points: list
    all_stationary_global: bool
    notes: list = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dict."""
        return asdict(self)


def _hessian_eigs(costs, i: int, z: np.ndarray, h: float) -> np.ndarray:
    """Eigenvalues of node i's Hessian at ``z``: the derived one of expression costs,
    else central differences of the gradient with step ``h``."""
    if costs.expression is not None:
        H = costs.node_hessian(i, z)
        return np.linalg.eigvalsh(0.5 * (H + H.T))
    m = z.size
    H = np.empty((m, m))
    for k in range(m):
        e = np.zeros(m)
        e[k] = h
        H[:, k] = (costs.node_gradient(i, z + e) - costs.node_gradient(i, z - e)) / (2 * h)
    H = 0.5 * (H + H.T)
    return np.linalg.eigvalsh(H)


def check_conditions(problem: Problem, radius: float | None = None, *, n_samples: int = 512,
                     seed: int = 0, margin: float = 0.0) -> ConditionReport:
    """Check the assumptions of Theorems 1 and 2 for ``problem`` (see module docstring).

    Parameters
    ----------
    problem : Problem
    radius : float, optional
        Radius r of the region around x*; default the sup distance of the initial history
        from x* (at s = 0).
    n_samples : int
        Sobol samples of the region (per node, the same points).
    seed : int
        Seed of the samples.
    margin : float
        Extra width added to the region.
    """
    from scipy import optimize
    from scipy.stats import qmc

    if radius is not None:
        radius = checks.real(radius, "radius", positive=True)
    n_samples = checks.integer(n_samples, "n_samples", minimum=1)
    checks.fits(8.0 * 8 * n_samples * problem.n * problem.dim,
                f"{n_samples} sample points of {problem.n} nodes", "use fewer samples")
    costs, plant, n, m = problem.costs, problem.plant, problem.n, problem.dim
    xs = problem.optimum.x_star
    if radius is None:
        x0 = problem.history.initial_state(n, m)
        radius = float(np.max(np.linalg.norm(x0 - xs, axis=1)))
    half = radius + margin
    lo, hi = xs - half, xs + half
    pts = qmc.scale(qmc.Sobol(d=m, seed=seed).random(n_samples), lo, hi) if m > 1 else \
        np.linspace(lo[0], hi[0], n_samples)[:, None]
    notes: list[str] = []
    # Assumption 1 -------------------------------------------------------------
    gabs = np.empty((n_samples, n))
    for s, z in enumerate(pts):
        gabs[s] = np.abs(plant.gain(np.broadcast_to(z, (n, m)).copy()))
    g_min = gabs.min(axis=0)
    g_max = gabs.max(axis=0)
    a1 = bool(np.all(g_min > plant.g_min))
    if not a1:
        notes.append("Assumption 1 fails: |g_i| reaches (near) zero on the region; the feedback "
                     "linearisation u = g^-1(...) is undefined there.")
    # Assumptions 2-4 -------------------------------------------------------------
    hstep = 1e-5 * max(1.0, half)
    lips, mins, pls = [], [], []
    for i in range(n):
        eig = np.array([_hessian_eigs(costs, i, z, hstep) for z in pts])
        lips.append(float(np.abs(eig).max()))
        mins.append(float(eig.min()))
        res = optimize.minimize(lambda z: costs.node_value(i, z), xs,
                                jac=lambda z: costs.node_gradient(i, z), method="BFGS")
        # node i's own minimum: take the best of BFGS and the samples
        vals = np.array([costs.node_value(i, z) for z in pts])
        phimin = min(float(res.fun), float(vals.min()))
        grads = np.array([costs.node_gradient(i, z) for z in pts])
        gap = vals - phimin
        ok = gap > 1e-9 * max(1.0, abs(phimin))
        ratio = 0.5 * np.sum(grads[ok] ** 2, axis=1) / gap[ok]
        pls.append(float(ratio.min()) if ratio.size else float("nan"))
    a2 = bool(np.all(np.isfinite(lips)))
    a3 = bool(np.all(np.array(mins) > 0))
    a4 = bool(np.all(np.array(pls) > 1e-8))
    if not a3:
        notes.append(f"Assumption 3 fails: the smallest Hessian eigenvalue on the region is "
                     f"{min(mins):.3g} < 0 (phi_i not strongly convex there); Theorem 1 does not apply.")
    if not a4:
        notes.append("Assumption 4 fails on the samples (P-L constant 0): some node cost has a "
                     "non-minimal stationary point or a flat region.")
    eps_req = 2.0 * n
    eps = getattr(problem.controller, "eps", None)   # (the theorems are about the SIDT law)
    eps_ok = eps is not None and eps >= eps_req
    if eps is None:
        notes.append(f"controller {problem.controller.name!r} has no eps: Theorems 1 and 2 are "
                     "about the SIDT law and do not apply to it.")
    elif not eps_ok:
        notes.append(f"eps = {eps:g} < 2n = {eps_req:g}: Theorems 1 and 2 do not "
                     "apply (the sign term need not dominate the disagreement).")
    t1 = bool(eps_ok and a1 and a2 and a3)
    t2 = bool(eps_ok and a1 and a2 and a4)
    if not (t1 or t2):
        notes.append("Neither theorem applies: any convergence observed is empirical only.")
    opt = problem.optimum
    stat = [list(map(float, p)) for p in opt.stationary]
    phis = [costs.total(np.asarray(p)) for p in opt.stationary]
    all_global = bool(all(abs(v - opt.phi_star) <= 1e-8 * max(1.0, abs(opt.phi_star)) for v in phis))
    if not all_global:
        notes.append("Phi has stationary points that are not global minima: the aggregate cost "
                     "is not P-L, whatever the per-node checks say.")
    return ConditionReport(
        radius=float(radius), region=[lo.tolist(), hi.tolist()], n_samples=int(n_samples),
        eps=None if eps is None else float(eps), eps_required=eps_req, eps_ok=bool(eps_ok),
        g_min_abs=g_min.tolist(), g_max_abs=g_max.tolist(), assumption1=a1,
        lipschitz=lips, assumption2=a2, strong_convexity=mins, assumption3=a3,
        pl_constant=pls, assumption4=a4, theorem1_applies=t1, theorem2_applies=t2,
        stationary_points=stat, all_stationary_global=all_global, notes=notes,
    )
