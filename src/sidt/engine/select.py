"""Which kernel runs a batch, and how much memory the run needs (checked before allocating).

:func:`choose` asks each kernel's ``supports`` (the general kernel's first: the others'
scope lies within its), :func:`memory_estimate` sizes the arrays the chosen kernel
allocates, and :func:`check_memory` refuses a run that would not fit in the memory
available now.  :func:`sidt.simulate_batch` is the front end that calls them.
"""

from __future__ import annotations

import os
from typing import Any, Callable, Sequence

from ..errors import ConfigError

__all__ = ["KERNELS", "choose", "memory_estimate", "check_memory", "members_alive",
           "available_memory", "ring_slots", "fmt_bytes"]

#: the ``kernel=`` choices of :func:`sidt.simulate`
KERNELS = ("auto", "fast", "lockstep", "general")

#: node-steps (members x nodes x steps) from which ``kernel="auto"`` compiles the fused or
#: lock-step kernel's copy for a model of your own when it is not compiled yet.  Below, the
#: general kernel's copy runs it: it compiles in ~5-10 s where those take 30-60 s on a
#: 2-core machine, and the general kernel runs 10^8 node-steps in ~10-20 s.
OWN_MODEL_FAST_FROM = 3e8


def choose(problems: Sequence[Any], method: Any, splits: Sequence[tuple[int, float]],
           use_tab: Any, hetero: Any, ctrl_p: Any, kernel: str, locate: bool,
           work: float = 0.0, ready: Callable[[str], bool] | None = None) -> str:
    """The kernel that runs this batch: ``"lockstep"``, ``"fast"`` or ``"general"``.

    ``kernel="auto"`` takes the first that applies; a kernel asked for by name that cannot
    run the batch, and a batch no kernel can run, raise :class:`ConfigError` saying why.

    For a model of your own (:func:`sidt.engine.compose.own_families`: an expression
    model), ``auto`` takes the fused or lock-step kernel only when its loop for that model
    is compiled already (``ready(kernel)``: in this process or in the disk cache) or the
    batch's ``work`` (node-steps) reaches :data:`OWN_MODEL_FAST_FROM`; else the general
    kernel, whose loop compiles in a fraction of the time.  Only where the kernels give the
    same bits (networks of one block, ``sidt.engine.fused.ONE_BLOCK_MAX`` nodes, without
    located kinks: docs/kernels.md), so the result never depends on what was compiled.
    """
    fast = _choose(problems, method, splits, use_tab, hetero, ctrl_p, kernel, locate)
    if (kernel != "auto" or fast == "general" or work >= OWN_MODEL_FAST_FROM or ready is None
            or locate):
        return fast
    from .compose import own_families
    from .fused import ONE_BLOCK_MAX

    first = problems[0]
    if first.n <= ONE_BLOCK_MAX and own_families(first.plant, first.costs) and not ready(fast):
        return "general"
    return fast


def _choose(problems: Sequence[Any], method: Any, splits: Sequence[tuple[int, float]],
            use_tab: Any, hetero: Any, ctrl_p: Any, kernel: str, locate: bool) -> str:
    """:func:`choose` without the compile-time rule for models of your own."""
    from . import fused, general, lockstep  # (where needed: importing sidt stays cheap)

    if kernel not in KERNELS:
        raise ConfigError(f"kernel must be auto, fast, lockstep or general; got {kernel!r}")
    why_general = general.supports(problems)
    if why_general is not None:
        raise ConfigError(f"sidt cannot run this problem: {why_general}")
    if kernel == "general":
        return "general"
    why_fast = fused.supports(problems, method, splits, use_tab, hetero, ctrl_p, locate)
    if why_fast is not None:
        if kernel in ("fast", "lockstep"):
            raise ConfigError(f"kernel={kernel!r} cannot run this problem: {why_fast}; use "
                              "kernel='general' (or 'auto')")
        return "general"
    if kernel == "fast":
        return "fast"
    why_lock = lockstep.supports(problems, splits, ctrl_p, locate)
    if why_lock is not None and kernel == "lockstep":
        raise ConfigError(f"kernel='lockstep' cannot run this batch: {why_lock}; use "
                          "kernel='auto'")
    return "lockstep" if why_lock is None else "fast"


def memory_estimate(B: int, n: int, m: int, k_delay: int, hermite: bool, n_hist: int,
                    n_saved: int, kernel: str = "general", threads: int = 1,
                    mode: str = "members") -> dict[str, int]:
    """Bytes a batched run allocates, by part.

    Parameters
    ----------
    B, n, m : int
        Batch members, nodes, state dimension.
    k_delay : int
        ``K = d / dt`` (steps of the delay, rounded up).
    hermite : bool
        Whether derivatives are stored too (RK4: cubic Hermite reads of the past).
    n_hist, n_saved : int
        History samples on the grid (1 for constant histories) and saved times.
    kernel : {"general", "fast", "lockstep"}
        The kernel that runs (each keeps its own work arrays).
    threads : int
        numba threads: members run in parallel, and each member (a chunk of
        ``sidt.engine.lockstep.CHUNK`` members in lock step) holds its ring only while it
        runs, so at most ``threads`` members' (chunks') rings exist at once.
    mode : {"members", "nodes"}
        ``"nodes"``: one member at a time (its node loops on the threads).

    Returns
    -------
    dict
        ``delay_buffer``: the rings of past states alive at once, (K + 3) x members x n x m
        floats, doubled for Hermite interpolation (the fused kernel's RK4 ring keeps up to
        ``sidt.engine.fused.TILE_STEPS - 1`` more slots for its step tiles:
        :func:`sidt.engine.fused.ring_slots`); ``history``: the initial history on the
        grid (values and derivatives, every member); ``saved``: the decimated trajectory;
        ``work``: the kernel's stage and scratch arrays plus the per-member result arrays;
        ``total``.
    """
    f = 8
    alive = members_alive(B, kernel, threads, mode)
    slots = ring_slots(k_delay, hermite, kernel, m)
    ring = slots * alive * n * m * f * (2 if hermite else 1)
    hist = 2 * n_hist * B * n * m * f + B * n * m * f
    saved = n_saved * B * n * m * f
    # arrays of n x m per running member (lock step: per lane; its chunk's three cost
    # copies, the carried feedback, the history's end derivative and the one at t = d, the
    # law's values at three points, a point's delayed states, gradient terms and their
    # magnitudes, the final window's extremes)
    # (fast: the carried feedback, the history's end and switch derivatives; with RK4 the
    # four numbers per node of the points 1 and 2 that the CSR blocks read)
    # (fast with m > 1, the vector loop: the general kernel's stage arrays, less its own)
    per_member = {"general": 16, "fast": (7 if hermite else 3) if m == 1 else 14,
                  "lockstep": 14}[kernel]
    work = alive * n * m * f * per_member + 3 * B * n * m * f  # + last state, window min/max
    return {"delay_buffer": ring, "history": hist, "saved": saved, "work": work,
            "total": ring + hist + saved + work}


def members_alive(B: int, kernel: str, threads: int, mode: str) -> int:
    """Members whose rings exist at once (see :func:`memory_estimate`)."""
    if mode == "nodes":
        return 1
    if kernel == "lockstep":
        from .lockstep import CHUNK

        return min(B, CHUNK * max(1, threads))
    return min(B, max(1, threads))


def available_memory() -> int | None:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def ring_slots(k_delay: int, hermite: bool, kernel: str, m: int = 1) -> int:
    """Slots of one member's ring in ``kernel`` (for states in R^m)."""
    if kernel != "fast" or m > 1:
        return k_delay + 3
    from .fused import ring_slots as fused_ring_slots

    return fused_ring_slots(k_delay, hermite)


def check_memory(B: int, n: int, m: int, k_delay: int, hermite: bool, n_hist: int,
                  n_saved: int, kernel: str, threads: int, mode: str) -> None:
    est = memory_estimate(B, n, m, k_delay, hermite, n_hist, n_saved, kernel, threads, mode)
    alive = members_alive(B, kernel, threads, mode)
    avail = available_memory()
    if avail is not None and est["total"] > 0.9 * avail:
        raise ConfigError(
            f"this run needs about {fmt_bytes(est['total'])} (delay buffer "
            f"{fmt_bytes(est['delay_buffer'])} = (d/dt + {ring_slots(k_delay, hermite, kernel, m) - k_delay}) x "
            f"{alive} x {n} x {m} x 8 B"
            f"{' x 2 for rk4' if hermite else ''}; saved trajectory {fmt_bytes(est['saved'])}) but "
            f"only {fmt_bytes(avail)} are available; use a larger dt, fewer batch members, "
            "euler/heun (no stored derivatives), or save less (save_every)"
        )


def fmt_bytes(b: float) -> str:
    """A byte count for people: ``512 B``, ``3.20 MiB``, ``7.3e9 GiB`` (never 800 digits)."""
    if b >= 2.0 ** 40:
        mant, _, exp = f"{b / 2.0 ** 30:.2g}".partition("e")
        return f"{mant}e{int(exp)} GiB" if exp else f"{mant} GiB"
    for unit, size in (("GiB", 2.0 ** 30), ("MiB", 2.0 ** 20), ("KiB", 2.0 ** 10)):
        if b >= size:
            return f"{b / size:.2f} {unit}"
    return f"{b:.0f} B"
