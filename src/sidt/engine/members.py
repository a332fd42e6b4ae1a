"""Compiled member loops: build-time variants of one loop, and the batch driver.

Every kernel is one compiled function that advances one batch member (or, for the
lock-step kernel, one chunk of members).  Python calls it once per member; members run
on a pool of threads (the loops are compiled ``nogil``), each writing only its own
slices, so the result does not depend on the number of threads.

Why not a compiled ``prange`` over the members: numba links a callee's optimised LLVM
module into its caller's and optimises the whole again, and lowers a parallel loop's body
as one more function.  A parallel wrapper around a member loop of several thousand lines
therefore compiled the loop's machine code two or three times over (measured on a 2-core
Zen 3 VM: the general kernel's wrapper alone took 86 of its 321 s cold compile).  The
call per member costs about 15 us (measured there: a 400-member batch of 2-step fused RK4
runs, one thread, 14 us per member in all), which a member's run amortises.

Before the first member runs, the loop is compiled (or loaded from numba's disk cache) for
the members' argument types (:func:`compile_for`), so that the caller can time the
compilation apart from the run (``Result.compile_time`` and ``Result.wall_time``).

Variants of one loop (:func:`compiled_variant`) replace module-level constants that guard
rarely used paths (``if _KINKS:``): numba prunes a branch on a constant global before type
inference, so a variant without those paths does not compile them at all.  Each variant
has its own name, hence its own entry in numba's disk cache.
"""

from __future__ import annotations

import sys
import threading
import time
import types
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Callable, Sequence

import numba as nb
import numpy as np

__all__ = ["compile_for", "compiled_variant", "run_members"]


def compiled_variant(dispatcher: Any, name: str, *, parallel: bool = False,
                     inline: str | None = None, fastmath: Any = None,
                     **constants: Any) -> Any:
    """A cached ``nogil`` compilation of ``dispatcher``'s Python function under ``name``.

    Parameters
    ----------
    dispatcher : numba dispatcher
        The template loop (``@numba.njit``); it is not compiled itself.
    name : str
        The variant's name (its numba cache entry).
    parallel : bool
        Compile with ``parallel=True`` (the loop's ``prange`` node loops on numba's threads).
    inline : {"always", "never"}, optional
        numba's ``inline`` option of the variant (default: the template's).
    fastmath : bool or set of str, optional
        numba's ``fastmath`` option of the variant (default: the template's).
    **constants
        Module-level names the variant sees with other values (compile-time constants).
        The variant then sees a copy of the module's globals taken now: build variants
        after the functions they call are defined, and do not patch those globals later.

    Returns
    -------
    numba dispatcher
    """
    py = dispatcher.py_func
    glb = py.__globals__
    if constants:
        missing = sorted(set(constants) - set(glb))
        if missing:
            raise KeyError(f"{py.__name__} has no module-level names {missing}")
        glb = {**glb, **constants}
    fn = types.FunctionType(py.__code__.replace(co_name=name, co_qualname=name), glb, name,
                            py.__defaults__, py.__closure__)
    fn.__qualname__ = name
    fn.__module__ = py.__module__
    opts = dispatcher.targetoptions
    fast = opts.get("fastmath", False) if fastmath is None else fastmath
    return nb.njit(fn, cache=True, nogil=True, parallel=parallel,
                   error_model=opts.get("error_model", "python"),
                   inline=inline or opts.get("inline", "never"), fastmath=fast)


def _arg_key(a: Any) -> Any:
    """What numba's type of argument ``a`` depends on, cheaply (an array's dtype, ndim,
    contiguity, writeability and alignment; a tuple's items; else the Python type)."""
    if isinstance(a, np.ndarray):
        f = a.flags
        return (a.dtype.str, a.ndim, f.c_contiguous, f.f_contiguous, f.writeable, f.aligned)
    if isinstance(a, tuple):
        return (tuple, *(_arg_key(x) for x in a))
    return type(a)


def compile_for(dispatcher: Any, args: Sequence[Any]) -> float:
    """Compile ``dispatcher`` for the types of ``args`` (or load it from numba's disk cache).

    numba's own typing of ~40 arguments takes ~0.35 ms, a third of a short ``simulate``
    call, so the argument kinds already seen are remembered on the dispatcher (as numba
    remembers its compiled signatures) and such a call costs ~35 us.  The kinds are what
    sidt's loops take (arrays, scalars, tuples of those); two arguments of one kind with
    different numba types (a namedtuple, an int above 2**63) would only move a compile
    into the first call, as before this check.

    Returns
    -------
    float
        The seconds this took: 0.0 when the dispatcher already had that signature (or is
        not a numba dispatcher).
    """
    if not hasattr(dispatcher, "typeof_pyval"):  # a plain Python callable: nothing to compile
        return 0.0
    key = tuple(_arg_key(a) for a in args)
    seen = dispatcher.__dict__.setdefault("_sidt_arg_kinds", set())
    if key in seen:
        return 0.0
    sig = tuple(dispatcher.typeof_pyval(a) for a in args)
    took = 0.0
    if sig not in dispatcher.overloads:
        t0 = time.perf_counter()
        notice = _slow_compile_notice()
        try:
            dispatcher.compile(sig)
        finally:
            if notice is not None:
                notice.cancel()
        took = time.perf_counter() - t0
    seen.add(key)
    return took


#: seconds a compile (or cache load) may take before a terminal user is told about it
NOTICE_AFTER = 2.0


def _slow_compile_notice() -> threading.Timer | None:
    """A timer that prints one line on stderr if the compile it guards is still running
    after :data:`NOTICE_AFTER` seconds (a cache load takes ~0.1 s; a cold compile tens of
    seconds).  Only when stderr is a terminal: scripts and pipes keep their output."""
    isatty = getattr(sys.stderr, "isatty", None)
    if not (callable(isatty) and isatty()):
        return None

    def say() -> None:
        print("sidt: compiling the simulation kernel for this kind of problem (first run "
              "only: it is cached on disk), this takes up to a minute or two ...",
              file=sys.stderr, flush=True)

    timer = threading.Timer(NOTICE_AFTER, say)
    timer.daemon = True
    timer.start()
    return timer


def run_members(loop: Any, member_args: Callable[[int], Sequence[Any]], count: int,
                threads: int) -> float:
    """Call ``loop(*member_args(b))`` for ``b = 0 .. count - 1``, on up to ``threads``
    threads.

    The calls must be independent (each writes only its own member's slices); an exception
    in one is raised here once every call has finished or failed.

    Returns
    -------
    float
        The seconds spent compiling ``loop`` (or loading it from the cache) for the
        members' argument types before the first call (:func:`compile_for`; every member
        has member 0's types): 0.0 when it was ready.
    """
    if count <= 0:
        return 0.0
    compile_s = compile_for(loop, member_args(0))

    def task(b: int) -> None:
        loop(*member_args(b))

    if threads <= 1 or count <= 1:
        for b in range(count):
            task(b)
        return compile_s
    with ThreadPoolExecutor(max_workers=min(threads, count)) as pool:
        for _ in pool.map(task, range(count)):
            pass
    return compile_s
