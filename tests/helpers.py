"""Independent numpy reference implementations used by the tests.

Nothing here calls sidt's compiled code: these are written from the equations in the
brief / paper so the tests compare two independent implementations.
"""

from __future__ import annotations

import numpy as np

PAPER_LAPLACIAN = np.array(
    [
        [3, -1, -1, -1, 0],
        [-1, 2, -1, 0, 0],
        [-1, -1, 2, 0, 0],
        [-1, 0, 0, 2, -1],
        [0, 0, 0, -1, 1],
    ],
    dtype=float,
)
PAPER_X0 = np.array([-5.0, -2.5, 0.0, 2.5, 5.0])
# paper-convex costs phi_i = x^2 + i x + i, i = 1..5
PAPER_B = np.arange(1.0, 6.0)


def switch_term(diff: np.ndarray, switch: str, sigma: float) -> np.ndarray:
    """S(y_j - y_i) for an array of differences of shape (..., m)."""
    if switch == "sign":
        return np.sign(diff)
    nrm = np.linalg.norm(diff, axis=-1, keepdims=True)
    return diff / np.maximum(sigma, nrm)


def ubar(adjacency: np.ndarray, y: np.ndarray, grads: np.ndarray, *, theta: float, eps: float,
         k0: float, switch: str = "sign", sigma: float = 0.05) -> np.ndarray:
    """The SIDT virtual input ubar_i for states y (n, m) with gradients grads (n, m)."""
    A = np.asarray(adjacency, float)
    y = np.asarray(y, float)
    ueta = -k0 * np.asarray(grads, float)
    nrm = np.linalg.norm(ueta, axis=1)
    D = y[None, :, :] - y[:, None, :]  # D[i, j] = y_j - y_i
    consensus = theta * np.einsum("ij,ijk->ik", A, D)
    W = (A > 0) * (nrm[:, None] + nrm[None, :])  # unweighted neighbour sum, wp_ij
    sw = eps * np.einsum("ij,ijk->ik", W, switch_term(D, switch, sigma))
    return consensus + sw + ueta


def control(adjacency, y, grads, f, g, **gains) -> np.ndarray:
    """u_i = g_i^-1 (ubar_i - f_i(y_i))."""
    return (ubar(adjacency, y, grads, **gains) - np.asarray(f, float)) / np.asarray(g, float)[:, None]


def adjacency_from_laplacian(L: np.ndarray) -> np.ndarray:
    A = -np.asarray(L, float).copy()
    np.fill_diagonal(A, 0.0)
    return A


def sweep_over_controller(tmp_path, scenario: str, controller: str, base: str,
                          axes: str):
    """A parsed sweep (:func:`sidt.sweep.parse_sweep`) over built-in ``scenario`` with its
    ``[controller]`` table replaced by ``controller`` (TOML lines), ``base`` and ``axes``
    the sweep's ``[base]`` and ``[axes]`` lines."""
    import tomllib

    import sidt
    from sidt.sweep import parse_sweep

    scen = tmp_path / f"{scenario}-controller.toml"
    text = sidt.scenarios.path_of(scenario).read_text()
    table = text[text.index("[controller]"):text.index("[delay]")]
    scen.write_text(text.replace(table, "[controller]\n" + controller.strip() + "\n\n"))
    sweep = f'[sweep]\nscenario = "{scen}"\n[base]\n{base.strip()}\n[axes]\n{axes.strip()}\n'
    return parse_sweep(tomllib.loads(sweep), text=sweep)
