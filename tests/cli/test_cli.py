"""The command line: exit codes, one-line errors, JSON keys, files written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

from sidt.cli import main

REQUIRED_KEYS = {"scenario", "status", "message", "t_end", "delay", "x_star", "final_mean",
                 "consensus_error", "final_spread", "optimality_gap", "ultimate_bound",
                 "cost_gap", "final_window"}


def test_run_json_has_the_documented_keys(capsys):
    rc = main(["run", "paper-convex", "--delay", "0.03", "--t-end", "20", "--final-window", "5",
               "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert REQUIRED_KEYS <= set(out)
    assert out["status"] == "success"
    assert out["delay"] == 0.03 and out["t_end"] == 20
    assert out["x_star"] == pytest.approx([-1.5])
    assert abs(out["final_mean"][0] + 1.5) < 0.05


def test_run_options_reach_the_simulation(capsys):
    rc = main(["run", "paper-nonconvex", "--delay", "0.02", "--t-end", "10", "--final-window", "2",
               "--method", "heun", "--dt", "0.0005", "--switch", "sat", "--sigma", "0.1",
               "--history-input", "zero", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["method"], out["dt"], out["switch"], out["sigma"], out["history_input"]) == (
        "heun", 0.0005, "sat", 0.1, "zero")


def test_diverged_run_exits_1_and_still_writes(tmp_path, capsys):
    rc = main(["run", "paper-convex", "--delay", "0.6", "--out", str(tmp_path), "--json"])
    assert rc == 1
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "diverged" and out["t_fail"] > 0
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["status"] == "diverged"
    ds = xr.open_dataset(tmp_path / "trajectory.nc", engine="h5netcdf")
    assert ds.attrs["status"] == "diverged"
    assert float(ds.time[-1]) <= out["t_fail"]
    assert bool(ds.x.notnull().all())
    ds.close()


@pytest.mark.parametrize("argv, fragment", [
    (["run", "no-such-scenario"], "unknown scenario"),
    (["run", "paper-convex", "--delay", "0.0001"], "larger than the delay"),
    (["run", "paper-convex", "--delay", "-1"], "argument --delay: expected a number >= 0"),
    (["run", "paper-convex", "--sigma", "0", "--switch", "sat"],
     "argument --sigma: expected a number > 0"),
    (["run", "paper-convex", "--bogus"], "unrecognized arguments"),
])
def test_user_errors_exit_2_with_one_line(argv, fragment):
    proc = subprocess.run([sys.executable, "-m", "sidt.cli", *argv], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("sidt: error:")
    assert fragment in lines[0]
    assert "Traceback" not in proc.stderr


def test_bad_toml_key_is_a_user_error(tmp_path, capsys):
    src = Path(__file__).parents[2] / "src" / "sidt" / "scenarios" / "paper-convex.toml"
    text = src.read_text().replace("[controller]\n", "[controller]\ngain = 3\n")
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert main(["run", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'gain' in [controller]" in err and "valid keys" in err


def test_list(capsys):
    assert main(["list", "--json"]) == 0
    names = {it["name"] for it in json.loads(capsys.readouterr().out)}
    assert {"paper-convex", "paper-nonconvex"} <= names


def test_reproduce_writes_report_figures_and_json(tmp_path, capsys, monkeypatch):
    import sidt.reproduce as rep

    kernels = []

    def recording(problem, **kw):
        kernels.append(kw.get("kernel", "auto"))
        return simulate(problem, **kw)

    simulate = rep.simulate
    monkeypatch.setattr(rep, "simulate", recording)
    rc = main(["reproduce", "--out", str(tmp_path)])
    assert rc == 0
    # one kernel for all 16 runs (a fresh install compiles only it)
    assert kernels == [rep.KERNEL] * 16 and rep.KERNEL == "general"
    summary = json.loads((tmp_path / "summary.json").read_text())
    runs = summary["runs"]
    assert [(r["scenario"], r["delay"]) for r in runs] == [
        ("paper-convex", 0.0), ("paper-convex", 0.01), ("paper-convex", 0.03), ("paper-convex", 0.05),
        ("paper-nonconvex", 0.0), ("paper-nonconvex", 0.01), ("paper-nonconvex", 0.02),
        ("paper-nonconvex", 0.03)]
    assert all(r["status"] == "success" for r in runs)
    # every run re-simulated at dt/2 and within the stated tolerances
    assert all(r["dt_check"]["ok"] for r in runs)
    for r in runs:
        assert abs(r["final_mean"][0] - r["x_star"][0]) < 0.02
    # chattering grows with the delay (the practical-convergence residual)
    for scen in ("paper-convex", "paper-nonconvex"):
        spreads = [r["final_spread"] for r in runs if r["scenario"] == scen]
        assert spreads == sorted(spreads)
    report = (tmp_path / "REPORT.md").read_text()
    assert "| paper-convex | 0.05 | success | -1.50000 | -1.47 |" in report
    assert "## Discussion" in report
    for name in ("paper-convex-states.png", "paper-convex-costs.png",
                 "paper-nonconvex-states.png", "paper-nonconvex-costs.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_scenario_with_a_generated_topology(tmp_path, capsys):
    text = """
name = "ring-200"
[network]
topology = "ring"
n = 200
k = 2
[plant]
kind = "single-integrator"
[costs]
kind = "quadratic-scalar"
a = 1.0
b = 2.0
[controller]
eps = 4.0
[history]
value = 1.0
[simulation]
t_end = 2.0
final_window = 1.0
"""
    f = tmp_path / "ring.toml"
    f.write_text(text)
    assert main(["run", str(f), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["scenario"] == "ring-200" and out["x_star"] == pytest.approx([-1.0])
    # identical costs and states: every node follows x' = -k0 (2 x + 2) exactly
    assert out["consensus_error"] < 1e-12
    f.write_text(text.replace("k = 2", "kk = 2"))
    assert main(["run", str(f)]) == 2
    assert "has no parameter 'kk'; valid parameters: n, k, weight" in capsys.readouterr().err
