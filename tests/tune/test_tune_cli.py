"""``sidt tune`` on the command line: JSON keys, files, the tuned scenario read back by the
other commands, one-line errors."""

from __future__ import annotations

import json

import pytest

from sidt.cli import main

TINY = ["tune", "paper-convex", "--radius", "1", "--delay", "0.01", "--trials", "4",
        "--workers", "0", "--histories", "0", "--held-out", "16", "--t-end", "10",
        "--final-window", "2", "--tol-consensus", "5", "--tol-optimality", "0.5",
        "--tol-ultimate", "10", "--no-progress"]


def test_json_files_and_the_tuned_scenario(tmp_path, capsys):
    out = tmp_path / "tuned"
    rc = main([*TINY, "--objective", "ultimate-bound,effort", "--out", str(out), "--json",
               "--bounds", "eps=5:20:linear", "--gains", "theta,eps"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert {"best", "baseline", "pareto", "trials", "session", "n_simulations", "wall_time",
            "settings", "space"} <= set(res)
    assert res["settings"]["objectives"] == ["ultimate-bound", "effort"]
    assert [g["name"] for g in res["space"]["gains"]] == ["theta", "eps"]
    assert res["space"]["gains"][1] == {"name": "eps", "low": 5.0, "high": 20.0,
                                        "scale": "linear"}
    best = res["best"]
    for ens in ("tuning", "held_out"):
        assert best[ens]["ultimate_bound"] is not None and best[ens]["effort"] is not None
        assert res["baseline"][ens]["ultimate_bound"] is not None
    assert set(best["verdict"]) == {"ultimate-bound", "effort"}
    assert "theorem1_applies" in best["conditions"]
    assert res["n_simulations"] > res["session"]["n_simulations"] > 0
    names = {p.name for p in out.iterdir()}
    assert {"tune-paper-convex.json", "tune-paper-convex-history.png",
            "tune-paper-convex-pareto.png", "paper-convex-tuned.toml"} <= names
    toml = str(out / "paper-convex-tuned.toml")
    assert main(["run", toml, "--json", "--t-end", "2", "--final-window", "1"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["scenario"] == "paper-convex-tuned"
    assert main(["check", toml, "--json", "--samples", "8"]) == 0
    chk = json.loads(capsys.readouterr().out)
    assert chk["eps"] == pytest.approx(best["gains"]["eps"])


def test_table_names_the_baseline_and_the_held_out_check(capsys):
    assert main([*TINY, "--objective", "ultimate-bound", "--set", "controller.k0=0.2"]) == 0
    text = capsys.readouterr().out
    assert "baseline" in text and "held-out check" in text and "Theorem 1 applies" in text
    assert "0.2" in text    # the baseline k0 --set gave


@pytest.mark.parametrize("extra, message", [
    (["--resume"], "--resume needs --store"),
    (["--held-out", "8"], "at least 4x"),
    (["--objective", "effort"], "secondary objective"),
    (["--objective", "margin,bound"], "unknown objective 'bound'"),
    (["--bounds", "eps=5"], "NAME=LOW:HIGH"),
    (["--bounds", "sigma=0.1:1"], "not tuned"),
    (["--constraint", "eps>=3n"], "unknown constraint"),
    (["--scheduler", "tcp://127.0.0.1:9", "--workers", "1"], "local cluster only"),
])
def test_user_errors_are_one_line(extra, message, capsys):
    assert main([*TINY, *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_store_is_not_overwritten_without_resume(tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    args = [*TINY, "--objective", "ultimate-bound", "--trials", "2", "--store", str(store)]
    assert main([*args, "--json"]) == 0
    capsys.readouterr()
    assert main(args) == 2
    assert "pass --resume" in capsys.readouterr().err
    assert main([*args, "--resume", "--seed", "9"]) == 2
    assert "was made with other" in capsys.readouterr().err
    assert main([*args, "--resume", "--trials", "3", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert len(res["trials"]) == 3 and res["session"]["n_complete"] + \
        res["session"]["n_pruned"] == 1
    bad = tmp_path / "other.sqlite"
    bad.write_text("not a database")
    assert main([*TINY, "--store", str(bad)]) == 2
    assert "not an Optuna study file" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["paper-convex", "paper-nonconvex"])
def test_the_scenario_file_written_reads_back_as_the_same_problem(name, tmp_path):
    from sidt import scenarios
    from sidt.tuning.report import scenario_toml

    p = scenarios.load(name).with_(theta=0.123456789012345, eps=17.5)
    path = tmp_path / "s.toml"
    path.write_text(scenario_toml(p.to_dict()))
    assert scenarios.load(str(path)).to_dict() == p.to_dict()


def test_an_existing_dask_scheduler_runs_the_trials(capsys):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        i = TINY.index("--workers")
        args = TINY[:i] + TINY[i + 2:]
        rc = main([*args, "--objective", "ultimate-bound", "--trials", "3",
                   "--scheduler", cluster.scheduler_address, "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert res["session"]["threads"] == 1 and len(res["trials"]) == 3
