"""sweep-report: aggregates, d_bar(r), ultimate bound vs delay, heatmaps, JSON."""

from __future__ import annotations

import json
import shutil
import sqlite3

import pytest

from sidt.sweep import read_runs
from sidt.sweep.cli import main

from .conftest import N_RUNS

LOOSE = ["--tol-consensus", "10", "--tol-optimality", "10", "--tol-ultimate", "100"]


def _report(capsys, *argv) -> dict:
    assert main(["sweep-report", *map(str, argv), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _expected_d_bar(df, tol_ok):
    """Independent d_bar: largest delay with every run at d' <= d converged."""
    out = {}
    for (r, k0, eps), g in df.groupby(["radius", "k0", "eps"]):
        best = None
        for d in sorted(g["delay"].unique()):
            if tol_ok(g[g["delay"] == d]).all():
                best = d
            else:
                break
        out[(r, k0, eps)] = best
    return out


def test_report_json_and_d_bar(ref_store, tmp_path, capsys):
    rep = _report(capsys, ref_store, "--out", tmp_path / "rep", *LOOSE)
    assert rep["n_runs"] == N_RUNS and rep["n_done"] == N_RUNS and rep["complete"]
    assert rep["status_counts"]["diverged"] >= 32
    assert sum(rep["status_counts"].values()) == N_RUNS
    assert rep["axes"] == ["delay", "radius", "history", "k0", "eps"]
    assert len(rep["aggregates"]) == 20 and all(a["runs"] == 8 for a in rep["aggregates"])
    df = read_runs(ref_store)

    def ok(g):
        return ((g["status"] == "success") & (g["consensus_error"] <= 10)
                & (g["optimality_gap"] <= 10) & (g["ultimate_bound"] <= 100))

    want = _expected_d_bar(df, ok)
    got = {(r["radius"], r["k0"], r["eps"]): r["d_bar"] for r in rep["d_bar"]}
    assert got == want
    assert len(set(want.values())) > 1          # the radii differ: the check has teeth
    for r in rep["d_bar"]:
        assert r["first_failing_delay"] is not None and r["first_failing_delay"] > (r["d_bar"] or -1)
        assert r["failing_run"]["status"] in ("diverged", "success")
    # the default tolerances: nothing converges in t_end = 2 (optimality gap), so no d_bar
    strict = _report(capsys, ref_store, "--out", tmp_path / "rep2")
    assert all(r["d_bar"] is None for r in strict["d_bar"])
    # ultimate bound vs delay: max over the histories of successful runs
    row = next(b for b in rep["ultimate_bound_vs_delay"]
               if (b["delay"], b["radius"], b["k0"]) == (0.01, 2.0, 0.1))
    sel = df[(df["delay"] == 0.01) & (df["radius"] == 2.0) & (df["k0"] == 0.1)]
    assert row["ultimate_bound_max"] == sel["ultimate_bound"].max() and row["runs"] == 8


def test_figures_and_text(ref_store, tmp_path, capsys):
    out = tmp_path / "figs"
    assert main(["sweep-report", str(ref_store), "--out", str(out), "--heatmap", "ultimate_bound",
                 "delay", "radius", "--heatmap", "diverged", "delay", "k0", "--agg", "max"]) == 0
    text = capsys.readouterr().out
    assert f"{N_RUNS}/{N_RUNS} runs" in text and "d_bar" in text
    for name in ("heatmap-ultimate_bound-delay-radius.png", "heatmap-diverged-delay-k0.png",
                 "d_bar.png", "ultimate_bound.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert len((out / "runs.csv").read_text().splitlines()) == N_RUNS + 1


@pytest.mark.parametrize("argv, fragment", [
    (["--heatmap", "nope", "delay", "radius"], "unknown metric 'nope' for --heatmap; valid:"),
    (["--heatmap", "converged", "delay", "theta"], "--heatmap axis 'theta' does not vary"),
])
def test_report_errors(ref_store, tmp_path, capsys, argv, fragment):
    assert main(["sweep-report", str(ref_store), "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0]


def test_report_of_a_missing_or_partial_store(ref_store, tmp_path, capsys):
    assert main(["sweep-report", str(tmp_path / "none.sqlite")]) == 2
    assert "does not exist" in capsys.readouterr().err
    part = tmp_path / "part.sqlite"
    shutil.copy(ref_store, part)
    con = sqlite3.connect(part)
    con.execute("DELETE FROM runs WHERE idx >= 50")
    con.commit()
    con.close()
    rep = _report(capsys, part, "--out", tmp_path / "p")
    assert rep["n_done"] == 50 and not rep["complete"]
    # plain SQL works on the store (as with DuckDB's sqlite scanner)
    con = sqlite3.connect(part)
    n, = con.execute("SELECT count(*) FROM runs WHERE status = 'success' AND delay < 0.1").fetchone()
    con.close()
    assert n == 50
