"""An expression model's code and its kernel copy are cached on disk: a second process
runs it without compiling (and without importing sympy).  Plain Python callables cannot be cached that way; they say in
one stderr line what their compile costs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np

from numba.core.caching import NullCache

import sidt
from sidt.engine.general import kernel_for
from sidt.engine.specialize import UNCACHED_NOTICE, hook_key
from sidt.families.scalar import composition_tag
from tests.expression_models import expression_copy

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = """
import json, time
t0 = time.perf_counter()
import sidt
from tests.expression_models import expression_copy
base, expr = expression_copy("paper-convex")
r = sidt.simulate(expr.with_(t_end=1.0, final_window=0.5, delay=0.01))
import sys
print(json.dumps({"compile": r.compile_time, "total": time.perf_counter() - t0,
                  "spread": r.metrics["final_spread"], "sympy": "sympy" in sys.modules}))
"""


def _process() -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), str(ROOT)])}
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_second_process_loads_the_kernel_without_compiling():
    first = _process()            # compiles on a cold cache, loads on a warm one
    second = _process()
    assert second["compile"] < 1.0, second
    assert not second["sympy"]        # the model came from the cache's index: nothing derived
    assert second["spread"] == first["spread"]
    # m = 1, at most three parameters: the model is a family of scalar formulas.  A run this
    # small takes the general kernel's loop composed with it (kernel="auto" compiles the
    # fused kernel's copy only for a larger run: sidt.engine.select.OWN_MODEL_FAST_FROM),
    # which is in numba's disk cache under their tag
    _, expr = expression_copy("paper-convex")
    tag = composition_tag(expr.plant.family, expr.costs.family)
    index = list(Path(numba.config.CACHE_DIR).rglob(f"general._run_member_plain__*{tag}-*.nbi"))
    assert len(index) >= 1, index


def _f(x, p):
    return -x


def _g(x, p):
    return 1.0


def test_python_callables_say_what_their_compile_costs(capsys):
    plant = sidt.plants.custom(2, 1, f=_f, g=_g)
    costs = sidt.costs.quadratic_scalar(2, 1.0, 0.0)
    capsys.readouterr()
    loop = kernel_for(plant, costs)          # builds the (lazy) copy: nothing compiles yet
    err = capsys.readouterr().err
    assert err == UNCACHED_NOTICE + "\n"
    assert "30-40 s in every new process" in err and "sidt.plants.expression" in err
    assert kernel_for(plant, costs) is loop   # memoised: said once
    assert capsys.readouterr().err == ""
    assert hook_key({"plant_f": plant.f}) is None
    assert isinstance(loop._cache, NullCache)              # compiled in every process
    _, expr = expression_copy("paper-convex")
    assert not isinstance(kernel_for(expr.plant, expr.costs)._cache, NullCache)


def test_generated_hooks_have_a_key_that_depends_on_the_model():
    a = sidt.costs.expression(2, phi="x**2 + k*x", params={"k": 1.0})
    b = sidt.costs.expression(2, phi="x**2 + k*x + 0.5", params={"k": 1.0})
    ka, kb = hook_key({"cost_values": a.value}), hook_key({"cost_values": b.value})
    assert ka and kb and ka != kb
    assert hook_key({"cost_values": a.with_params({"k": np.array([1.0, 2.0])}).value}) == ka


_READY = """
import sys
sys.path.insert(0, sys.argv[1])
import numba
import ready_mod
from sidt.engine.compose import is_compiled
print(is_compiled(ready_mod.f))
ready_mod.f(1.0)
print(is_compiled(ready_mod.f))
"""


def test_is_compiled_sees_this_process_and_the_disk_cache(tmp_path):
    """A function compiled in an earlier process is ready from numba's cache index (nothing
    loaded); a new one is not until it compiles."""
    (tmp_path / "ready_mod.py").write_text("import numba\n\n@numba.njit(cache=True)\n"
                                           "def f(x):\n    return 2.0 * x\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONPATH": str(ROOT / "src")}

    def run() -> list[str]:
        out = subprocess.run([sys.executable, "-c", _READY, str(tmp_path)], env=env,
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        return out.stdout.split()

    assert run() == ["False", "True"]
    assert run() == ["True", "True"]


def test_auto_runs_a_new_own_model_on_the_kernel_that_compiles_fastest(monkeypatch):
    """kernel="auto" takes the fused (or lock-step) kernel's copy for a model of your own
    only once it is compiled, or for a run large enough to repay its compile; a built-in
    model, and a kernel asked for by name, are not affected."""
    from sidt.engine import fused, select
    from sidt.integrators import RK4

    base, expr = expression_copy("paper-convex")

    def pick(problem, ready, work=1e6, kernel="auto", locate=False):
        ctrl_p = problem.controller.params()[None]
        asked = []

        def probe(which):
            asked.append(which)
            return ready

        got = select.choose([problem], RK4, [(10, 0.0)], np.array([False]), np.array([False]),
                            ctrl_p, kernel, locate, work=work, ready=probe)
        return got, asked

    assert pick(expr, ready=False) == ("general", ["fast"])
    assert pick(expr, ready=True) == ("fast", ["fast"])
    assert pick(expr, ready=False, work=select.OWN_MODEL_FAST_FROM) == ("fast", [])
    assert pick(expr, ready=False, kernel="fast") == ("fast", [])
    assert pick(base, ready=False) == ("fast", [])          # built-in families: compiled once
    # where the kernels' results differ (located kinks; several blocks), never by the cache
    assert pick(expr, ready=False, locate=True) == ("fast", [])
    monkeypatch.setattr(fused, "ONE_BLOCK_MAX", expr.n - 1)   # as if of several blocks
    assert pick(expr, ready=False) == ("fast", [])


def test_batch_kernel_names_the_kernel_a_run_of_that_length_takes():
    """sidt.simulate.batch_kernel: a new model of your own takes the general kernel for a
    short run and the fused one for a run that repays its compile (nothing runs here)."""
    import time

    from sidt.engine.select import OWN_MODEL_FAST_FROM
    from sidt.simulate import batch_kernel

    base = sidt.scenarios.load("paper-convex", delay=0.03)   # (d = 0 runs on the general kernel)
    tag = 1e-12 * (time.time_ns() % 10**6)           # a model nobody compiled
    p = base.with_(plant=sidt.plants.expression(5, f=f"x**2 + {tag!r}*x"))
    dt = p.solver.dt
    assert batch_kernel([p]) == "general"
    long = p.with_(t_end=OWN_MODEL_FAST_FROM / 5 * dt, final_window=1.0)
    assert batch_kernel([long]) == "fast"
    assert batch_kernel([long], kernel="general") == "general"
    assert batch_kernel([base]) == "fast"
