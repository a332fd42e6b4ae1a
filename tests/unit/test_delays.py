"""Delay models: time-varying and sampled-data delays against the constant-delay path."""

from __future__ import annotations

import numpy as np
import pytest

import sidt
from sidt.delays import ConstantDelay, SampledDelay, TimeVaryingDelay


@pytest.fixture(scope="module")
def base():
    return sidt.scenarios.load("paper-convex", t_end=5.0, final_window=1.0)


@pytest.mark.parametrize("method", ["euler", "heun", "rk4"])
@pytest.mark.parametrize("d", [0.03, 0.0305])   # on and off the step grid
def test_constant_time_varying_delay_reproduces_the_constant_delay_exactly(base, method, d):
    a = sidt.simulate(base.with_(delay=d), method=method)
    b = sidt.simulate(base.with_(delay_model=TimeVaryingDelay(lambda t: np.full_like(t, d), d)),
                      method=method)
    np.testing.assert_array_equal(a.states, b.states)
    assert b.summary()["delay_model"]["d_max"] == d


def test_constant_delay_model_is_the_plain_delay(base):
    p = base.with_(delay_model=ConstantDelay(0.02))
    assert p.delay == 0.02 and p.delay_model is None


def test_sampled_data_converges_to_the_continuous_run_as_the_period_shrinks(base):
    """Zero-order hold with period T on top of the delay d: with Euler and T = dt the held
    sample is exactly the continuous delayed state (identical runs); the difference shrinks
    as T -> dt (tolerance: monotone decrease, and below 0.2 at T = 2 dt on the smooth sat
    variant)."""
    p = base.with_(switch="sat", sigma=0.5)
    cont = sidt.simulate(p.with_(delay=0.03), method="euler")
    diffs = []
    for T in (0.008, 0.004, 0.002, 0.001):
        r = sidt.simulate(p.with_(delay_model=SampledDelay(T, 0.03)), method="euler")
        diffs.append(float(np.abs(r.states - cont.states).max()))
    assert diffs == sorted(diffs, reverse=True)
    assert diffs[-1] == 0.0 and diffs[-2] < 0.2


def test_sampled_instants_with_jitter_are_seeded_and_ordered():
    m = SampledDelay(0.01, 0.02, jitter=0.004, seed=3)
    inst = m.instants(1.0)
    k = np.rint((inst - 0.002) / 0.01)
    assert np.all(np.diff(inst) > 0)
    assert np.all((inst - k * 0.01 >= -1e-12) & (inst - k * 0.01 <= 0.004 + 1e-12))
    np.testing.assert_array_equal(inst, SampledDelay(0.01, 0.02, jitter=0.004, seed=3).instants(1.0))
    assert not np.array_equal(inst, SampledDelay(0.01, 0.02, jitter=0.004, seed=4).instants(1.0))
    # s(t) is the latest instant <= t - d, and the held value is constant between instants
    t = np.linspace(0.1, 0.9, 200)
    s = m.delayed_time(t, left=False)
    assert np.all(s <= t - 0.02 + 1e-12) and np.all(t - 0.02 - s < 0.01 + 0.004)


def test_periodic_and_random_delays_run_and_report(base):
    r = sidt.simulate(base.with_(delay_model=TimeVaryingDelay.periodic(0.03, 0.02, 2.0)))
    s = r.summary()
    assert s["status"] == "success" and s["delay"] == 0.05
    assert s["delay_model"]["kind"] == "periodic"
    m = TimeVaryingDelay.piecewise_random(0.01, 0.05, 0.5, seed=1)
    t = np.linspace(0, 5, 1001)
    d = m.fn(t)
    assert d.min() >= 0.01 and d.max() <= 0.05 and np.unique(d).size > 3
    r2 = sidt.simulate(base.with_(delay_model=m))
    r3 = sidt.simulate(base.with_(delay_model=TimeVaryingDelay.piecewise_random(0.01, 0.05, 0.5, seed=1)))
    np.testing.assert_array_equal(r2.states, r3.states)


def test_delay_model_validation(base):
    with pytest.raises(sidt.ConfigError, match="would be negative"):
        TimeVaryingDelay.periodic(0.01, 0.02, 1.0)
    with pytest.raises(sidt.ConfigError, match="below dt"):
        sidt.simulate(base.with_(delay_model=TimeVaryingDelay.periodic(0.01, 0.0095, 3.0)))
    with pytest.raises(sidt.ConfigError, match="jitter must be in"):
        SampledDelay(0.01, jitter=0.02)
    with pytest.raises(sidt.ConfigError, match="delay_model must be"):
        base.with_(delay_model=0.3)


def test_delay_models_in_scenario_files(tmp_path):
    src = sidt.scenarios.path_of("paper-convex").read_text()
    for table, kind in (("kind = \"periodic\"\nd0 = 0.03\namplitude = 0.01\nomega = 2.0", "periodic"),
                        ("kind = \"sampled\"\nperiod = 0.01\nvalue = 0.02\njitter = 0.002", "sampled"),
                        ("kind = \"piecewise-random\"\nd_min = 0.01\nd_max = 0.03\nhold = 1.0", "piecewise-random")):
        f = tmp_path / f"{kind}.toml"
        f.write_text(src.replace("[delay]\nvalue = 0.0", "[delay]\n" + table))
        p = sidt.scenarios.load(str(f))
        assert p.delay_model.describe()["kind"] == kind
    f.write_text(src.replace("[delay]\nvalue = 0.0", "[delay]\nkind = \"periodic\"\nd0 = 0.03"))
    with pytest.raises(sidt.ConfigError, match="needs amplitude"):
        sidt.scenarios.load(str(f))
    f.write_text(src.replace("[delay]\nvalue = 0.0", "[delay]\nkind = \"sampled\"\nperiod = 0.01\nomega = 1"))
    with pytest.raises(sidt.ConfigError, match="unknown key 'omega'"):
        sidt.scenarios.load(str(f))


def test_cli_delay_model(capsys):
    from sidt.cli import main
    import json

    assert main(["run", "paper-convex", "--t-end", "5", "--final-window", "1",
                 "--delay-model", "periodic:0.03,0.01,2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["delay_model"]["kind"] == "periodic" and out["delay"] == 0.04
    with pytest.raises(SystemExit) as exc:   # argparse errors exit 2 with one line
        main(["run", "paper-convex", "--delay-model", "wobbly:1"])
    assert exc.value.code == 2
    assert "bad delay model 'wobbly:1'" in capsys.readouterr().err
