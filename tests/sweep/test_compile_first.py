"""Before a local sweep starts its workers, the client runs a two-step copy of the first
task (and the workers' warm-up), so the kernels are compiled once and the workers load
them from numba's disk cache."""

from __future__ import annotations

import importlib

import pytest

from sidt.sweep import runner
from sidt.sweep.runner import compile_first, make_chunks


def test_compile_first_runs_a_two_step_copy_of_the_first_task(plan, monkeypatch):
    warmed = []
    monkeypatch.setattr("sidt.sweep.tasks.warm_up", lambda: warmed.append(True) or {})
    chunk = make_chunks(plan.runs, 4)[0]
    out = compile_first(plan, chunk)
    assert warmed == [True]
    assert [row["key"] for row in out["rows"]] == [r.key for r in chunk]
    for r, row in zip(chunk, out["rows"]):
        dt = r.params["dt"]
        assert row["summary"]["t_end"] == 2 * dt and r.params["t_end"] != 2 * dt


class _Stop(Exception):
    pass


def test_a_local_sweep_compiles_before_it_starts_the_workers(plan, monkeypatch, tmp_path):
    order = []
    monkeypatch.setattr(runner, "compile_first", lambda p, chunk: order.append(("compile", len(chunk))))

    def start(*args):
        order.append(("start",))
        raise _Stop

    monkeypatch.setattr(runner, "_start_client", start)
    with pytest.raises(_Stop):
        runner.run_sweep(plan, tmp_path / "s.sqlite", workers=2, progress=False, echo=lambda s: None)
    assert [o[0] for o in order] == ["compile", "start"] and order[0][1] >= 1
    order.clear()
    with pytest.raises(_Stop):   # an existing cluster: its workers have caches of their own
        runner.run_sweep(plan, tmp_path / "t.sqlite", scheduler="tcp://127.0.0.1:1",
                         progress=False, echo=lambda s: None)
    assert order == [("start",)]


def test_compile_first_compiles_the_kernel_of_the_whole_task(plan, monkeypatch):
    """The two-step copy runs on the kernel the full-length task takes (for a model of your
    own kernel="auto" weighs the run's length), so the workers find it compiled."""
    seen = {}
    monkeypatch.setattr("sidt.sweep.tasks.warm_up", lambda: {})

    def kernel_of(problems, **kw):
        seen["t_end"] = [p.t_end for p in problems]
        return "general"

    # (the module: the package's attribute sidt.simulate is the function)
    monkeypatch.setattr(importlib.import_module("sidt.simulate"), "batch_kernel", kernel_of)
    monkeypatch.setattr("sidt.sweep.tasks.run_chunk",
                        lambda spec, runs, kernel="auto": seen.setdefault("kernel", kernel))
    chunk = make_chunks(plan.runs, 4)[0]
    compile_first(plan, chunk)
    assert seen["kernel"] == "general"
    assert seen["t_end"] == [r.params["t_end"] for r in chunk]
