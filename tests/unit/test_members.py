"""The member-loop machinery: build-time variants and the threaded batch driver."""

from __future__ import annotations

import threading

import numba as nb
import numpy as np
import pytest

from sidt.engine import general as K
from sidt.engine.members import compile_for, compiled_variant, run_members

_GUARD = True


@nb.njit
def _untypable(x):  # pragma: no cover - compiled (never: it does not type)
    return x.no_such_attribute


@nb.njit
def _template(x, on):  # pragma: no cover - compiled
    y = 1.0
    if _GUARD:
        if on:
            y = _untypable(x)
    return y + x


def test_variant_prunes_the_guarded_path_before_typing():
    """A branch on a constant the variant sets to False is not compiled at all (here it
    would not even type), the variant is nogil, and it has its own name."""
    plain = compiled_variant(_template, "_template_plain", _GUARD=False)
    assert plain(2.0, True) == 3.0
    assert plain.py_func.__name__ == "_template_plain"
    assert plain.targetoptions["nogil"]
    with pytest.raises(nb.core.errors.TypingError):
        compiled_variant(_template, "_template_full")(2.0, True)


def test_variant_rejects_unknown_constants():
    with pytest.raises(KeyError, match="_NOT_A_GLOBAL"):
        compiled_variant(_template, "_template_bad", _NOT_A_GLOBAL=1)


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_run_members_runs_every_task_once(threads):
    seen = np.zeros(17, dtype=int)
    names = set()

    def task(b):
        seen[b] += 1
        names.add(threading.current_thread().name)

    assert run_members(task, lambda b: (b,), seen.size, threads) == 0.0  # nothing compiled
    assert np.all(seen == 1)
    assert len(names) <= threads


def test_run_members_raises_a_task_error():
    def task(b):
        if b == 3:
            raise ValueError("member 3")

    with pytest.raises(ValueError, match="member 3"):
        run_members(task, lambda b: (b,), 8, 2)


def test_the_loop_is_compiled_and_timed_before_the_members_run():
    """``run_members`` compiles the loop for member 0's argument types first and returns
    the seconds that took (what ``Result.compile_time`` reports, and ``wall_time`` leaves
    out); a loop that already has the signature costs nothing."""
    @nb.njit(nogil=True)
    def loop(out, b):  # pragma: no cover - compiled
        out[b] = 2.0 * b

    out = np.zeros(6)
    assert compile_for(loop, (out, 0)) > 0.0
    assert len(loop.signatures) == 1
    assert compile_for(loop, (out, 5)) == 0.0  # same types
    assert run_members(loop, lambda b: (out, b), out.size, 2) == 0.0
    assert out.tolist() == [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]

    @nb.njit(nogil=True)
    def fresh(out, b):  # pragma: no cover - compiled
        out[b] = -1.0

    assert run_members(fresh, lambda b: (out, b), out.size, 2) > 0.0
    assert len(fresh.signatures) == 1 and np.all(out == -1.0)
    assert compile_for(fresh, (out.astype(np.float32), 0)) > 0.0  # new types: compiled
    assert len(fresh.signatures) == 2


def test_member_loop_names():
    assert K.member_loop_name("members", False) == "_run_member_plain"
    assert K.member_loop_name("members", True) == "_run_member_kinks"
    assert K.member_loop_name("members", False, True) == "_run_member_full"
    assert K.member_loop_name("members", True, True) == "_run_member_full"  # (no kinks there)
    assert K.member_loop_name("nodes", False) == "_run_member_nodes"
    assert K.member_loop_name("nodes", True) == "_run_member_nodes_kinks"
    assert K.member_loop_name("nodes", False, True) == "_run_member_nodes_full"
    for mode in ("members", "nodes"):
        for kinks, full in ((False, False), (True, False), (False, True)):
            loop = getattr(K, K.member_loop_name(mode, kinks, full))
            glb = loop.py_func.__globals__
            assert (glb["_KINKS"], glb["_HETERO"], glb["_PRED"]) == (kinks, full, full)
            assert loop.targetoptions.get("parallel", False) is (mode == "nodes")


def test_full_loops_for_node_delays_and_the_predictor():
    """Per-node delays and the predictor law take the full loops, the others the plain
    ones, which do not compile those paths (and refuse them if handed them anyway)."""
    import sidt

    p = sidt.scenarios.load("paper-convex", delay=0.02)
    assert not K.needs_full_loop([p])
    assert K.needs_full_loop([p, p.with_(delay=0.0, actuator_delays=[0.02] * 5)])
    assert K.needs_full_loop([p.with_(controller=sidt.controllers.make("sidt-predictor"))])


def test_a_plain_loop_refuses_node_delays(monkeypatch):
    """Handed a problem it does not compile the path for, a plain loop raises instead of
    running it as a uniform delay."""
    import sidt

    p = sidt.scenarios.load("paper-convex", t_end=0.05, final_window=0.01)
    monkeypatch.setattr(K, "needs_full_loop", lambda problems: False)
    with pytest.raises(ValueError, match="does not run per-node delays"):
        sidt.simulate(p.with_(delay=0.0, actuator_delays=[0.02] * 5), kernel="general")


def test_a_slow_compile_says_so_on_a_terminal_only(monkeypatch, capsys):
    """A compile still running after NOTICE_AFTER seconds prints one stderr line when stderr
    is a terminal, and nothing otherwise."""
    import sys
    import time as time_mod

    from sidt.engine import members

    class Slow:
        """A stand-in dispatcher whose compile takes a while."""

        overloads: dict = {}

        def typeof_pyval(self, a):
            return type(a)

        def compile(self, sig):
            time_mod.sleep(0.3)
            self.overloads[sig] = True

    monkeypatch.setattr(members, "NOTICE_AFTER", 0.05)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert compile_for(Slow(), (1.0,)) > 0.2
    assert capsys.readouterr().err.count("sidt: compiling the simulation kernel") == 1
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False, raising=False)
    Slow.overloads = {}
    compile_for(Slow(), (2.0,))
    assert capsys.readouterr().err == ""


def test_general_loops_compile_one_law_and_the_problems_families():
    """kernel_for composes a general loop with one law's hooks and with hooks copied for
    the problem's families (nothing compiles here: the copies are lazy)."""
    import sidt
    from sidt.controllers._dispatch import CALLED_LAW_HOOKS, LAW_HOOKS, LAWS

    p = sidt.scenarios.load("paper-nonconvex")
    for law in LAWS:
        # members loops (serial node loops) call the law's hooks; nodes loops inline them
        for entry, hooks in (("_run_member_plain", CALLED_LAW_HOOKS),
                             ("_run_member_nodes", LAW_HOOKS)):
            loop = K.kernel_for(p.plant, p.costs, entry, law=law)
            glb = loop.py_func.__globals__
            want = hooks[law.name][0].py_func.__name__
            assert glb["feedback"].py_func.__name__.startswith(want + "__"), law
            assert glb["plant_f"].py_func.__name__ == "plant_f__paper"
            assert glb["_accumulate"].py_func.__globals__["cost_values"].py_func.__name__ == (
                "cost_values__table2")
            assert K.kernel_for(p.plant, p.costs, entry, law=law) is loop
    assert CALLED_LAW_HOOKS.keys() == LAW_HOOKS.keys()
    # the parallel loops inline the law and the reads of the past: their node loops run on
    # numba's threads; the serial loops call them
    for name, inlined in (("_run_member_plain", "never"), ("_run_member_nodes", "always")):
        loop = getattr(K, name)
        assert loop.py_func.__globals__["_interp"].targetoptions["inline"] == inlined
