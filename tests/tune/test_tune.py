"""sidt.analysis.tune: reproducible slots, the baseline as the first trial, pruning,
held-out verification, a parallel (Dask) study sampling what a serial one does."""

from __future__ import annotations

import pytest

from sidt import scenarios
from sidt.analysis import tune
from sidt.errors import ConfigError
from sidt.tuning import build_space, measure
from sidt.tuning.measure import Settings, ensembles

STABILITY = {"consensus": 5.0, "optimality": 0.5, "ultimate": 10.0}


def _problem():
    return scenarios.load("paper-convex", t_end=10.0, final_window=2.0)


def _tune(**kw):
    args = dict(objectives=["ultimate-bound"], radii=[1.0], delay=0.01, trials=6, histories=0,
                seed=2, held_out=16, tolerances=STABILITY)
    args.update(kw)
    return tune(_problem(), **args)


def test_same_seed_same_trials_and_the_baseline_comes_first():
    a, b = _tune(), _tune(verify_result=False)
    assert [t["gains"] for t in a.trials] == [t["gains"] for t in b.trials]
    assert [t["values"] for t in a.trials] == [t["values"] for t in b.trials]
    assert a.trials[0]["gains"] == {"theta": 0.1, "eps": 11.0, "k0": 0.1}
    c = _tune(seed=3, verify_result=False)
    assert [t["gains"] for t in c.trials][1:] != [t["gains"] for t in a.trials][1:]
    # the best is at least as good as the baseline's trial on the tuning ensemble
    assert a.best["values"][0] <= a.trials[0]["values"][0]
    assert set(a.best["verdict"]["ultimate-bound"]) >= {"verdict", "better_held_out"}
    assert a.verification["n_histories"] == {"tuning": 4, "held_out": 16}
    assert a.baseline["held_out"]["ultimate_bound"] is not None


def test_margin_trials_above_the_best_are_pruned_with_the_reason():
    p = _problem()
    s = Settings(objectives=("margin",), radii=(1.0,), histories=0, held_out=16,
                 tolerances=STABILITY, d_max=0.2, n_grid=4, refine=1)
    hists = ensembles(p, s)
    full = measure(p, s, hists, want=["margin"])
    assert not full["pruned"] and full["margin"] is not None
    # a best-so-far one step below a delay where some history fails: hopeless, pruned
    fails_at = full["failing"]["bracket"][1]
    gated = measure(p, s, hists, want=["margin"], gate=fails_at - p.solver.dt)
    assert gated["pruned"] and "best so far" in gated["reason"]
    assert gated["n_simulations"] == len(hists[1.0])
    # a best-so-far below the margin: measured in full, the same margin
    low = measure(p, s, hists, want=["margin"], gate=0.0)
    assert not low["pruned"] and low["margin"] == full["margin"]


def test_search_space_defaults_overrides_and_constraints():
    ctrl = _problem().controller
    sp = build_space(ctrl, 5)
    assert sp.names == ("theta", "eps", "k0")          # sigma: unused by the sign law
    sp = build_space(ctrl, 5, table={"bounds": {"eps": [1.0, 40.0, "linear"]}},
                     constraints=["eps>=2n"])
    eps = sp.ranges[1]
    assert (eps.low, eps.high, eps.scale) == (10.0, 40.0, "linear")
    with pytest.raises(ConfigError, match="valid: eps, k0"):
        build_space(ctrl, 5, gains=["thetaa"])
    with pytest.raises(ConfigError, match="cannot hold"):
        build_space(ctrl, 5, bounds={"eps": [1.0, 5.0]}, constraints=["eps>=2n"])
    with pytest.raises(ConfigError, match="log scale needs low > 0"):
        build_space(ctrl, 5, bounds={"eps": [0.0, 5.0]})
    with pytest.raises(ConfigError, match="unknown constraint"):
        build_space(ctrl, 5, constraints=["eps>2"])
    with pytest.raises(ConfigError, match="not a number to tune"):
        build_space(ctrl, 5, gains=["switch"])


def test_settings_refuse_a_small_held_out_ensemble_and_bad_objectives():
    with pytest.raises(ConfigError, match="at least 4x"):
        Settings(histories=4, held_out=20)
    with pytest.raises(ConfigError, match="secondary"):
        Settings(objectives=("effort",))
    with pytest.raises(ConfigError, match="unknown objective"):
        Settings(objectives=("margins",))


def test_a_dask_study_samples_what_a_serial_one_with_the_same_lag_does():
    pytest.importorskip("distributed")
    # (12 trials: slots 10 and 11 are the first TPE samples, from the slots <= 8 and <= 9)
    serial = _tune(trials=12, lag=2, verify_result=False)
    dask = _tune(trials=12, workers=2, lag=2, verify_result=False)
    assert dask.lag == 2 and dask.session["threads"] == 2
    assert [t["gains"] for t in dask.trials] == [t["gains"] for t in serial.trials]
    assert [t["values"] for t in dask.trials] == [t["values"] for t in serial.trials]


def test_with_several_radii_the_worst_counts_and_names_the_failure():
    p = _problem()

    def run(radii):
        s = Settings(objectives=("margin",), radii=radii, histories=0, held_out=16,
                     tolerances=STABILITY, d_max=0.4, n_grid=8, refine=2)
        out = measure(p, s, ensembles(p, s), want=["margin"], prune=False)
        return out, {float(r): v for r, v in out["margins"].items()}

    out, margins = run((0.5, 2.0))
    assert margins[2.0] < margins[0.5]          # a larger ball tolerates less delay
    assert out["margin"] == margins[2.0] and out["failing"]["radius"] == 2.0
    # (t_end = 10 is too short for r = 5 even at d = 0: no margin, and it stays the worst
    # when a radius with a margin comes after it)
    out, margins = run((5.0, 0.5))
    assert margins[5.0] is None and margins[0.5] is not None
    assert out["margin"] is None and out["failing"]["radius"] == 5.0
