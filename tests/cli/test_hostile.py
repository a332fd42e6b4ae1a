"""Hostile inputs (issue 27): every user mistake is exit 2 (or a ``ConfigError``), one line
on stderr, no traceback, no file created or changed, nothing written outside the working
folder.

Each CLI case runs in-process (``sidt.cli.main``) in a fresh working folder holding the
files it needs; the whole temporary tree is fingerprinted before and after.
"""

from __future__ import annotations

import hashlib
import sqlite3
import subprocess
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

import sidt
from sidt.cli import main

#: a small, fast scenario (3 nodes, single integrators); cases replace one line of it
BASE = """\
name = "tiny"
[network]
laplacian = [[1, -1, 0], [-1, 2, -1], [0, -1, 1]]
[plant]
kind = "single-integrator"
[costs]
kind = "quadratic-scalar"
dim = 1
a = [1, 1, 1]
b = [1, 2, 3]
[controller]
kind = "sidt"
theta = 0.1
eps = 11.0
k0 = 0.1
[delay]
value = 0.0
[history]
kind = "constant"
value = [1.0, 0.0, -1.0]
[simulation]
t_end = 0.02
final_window = 0.01
dt = 0.001
"""

SWEEP = """\
[sweep]
scenario = "s.toml"
[base]
t_end = 0.02
final_window = 0.01
[axes]
delay = [0.0, 0.002]
"""


def _edit(text: str, old: str | None, new: str, extra: str) -> str:
    """``text`` with its one line starting ``old`` replaced by ``new``, ``extra`` appended."""
    lines = text.splitlines()
    if old is not None:
        hits = [i for i, ln in enumerate(lines) if ln.startswith(old)]
        assert len(hits) == 1, old
        lines[hits[0]] = new
    return "\n".join(lines) + "\n" + extra


def scen(old: str | None = None, new: str = "", *, extra: str = "") -> str:
    """BASE with the line starting ``old`` replaced by ``new`` (and ``extra`` appended)."""
    return _edit(BASE, old, new, extra)


def sweep(old: str | None = None, new: str = "", *, extra: str = "") -> str:
    """SWEEP with the line starting ``old`` replaced by ``new``."""
    return _edit(SWEEP, old, new, extra)


def _sqlite_other(path: Path) -> None:
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE mine (a INTEGER)")
    con.execute("INSERT INTO mine VALUES (1)")
    con.commit()
    con.close()


@dataclass
class Case:
    """One hostile CLI invocation: ``argv`` (``{w}`` is the working folder), the files to
    create first (text, bytes, ``"dir"`` for a folder, or a callable ``f(path)``), and a
    fragment the error line must contain."""

    id: str
    argv: list[str]
    fragment: str = ""
    files: dict[str, object] = field(default_factory=dict)


S = "s.toml"   # the scenario file most cases write
CASES = [
    # ---------------------------------------------------------------- CLI options
    Case("t-end-word", ["run", "paper-convex", "--t-end", "abc"], "expected a number"),
    Case("t-end-nan", ["run", "paper-convex", "--t-end", "nan"], "--t-end"),
    Case("t-end-inf", ["run", "paper-convex", "--t-end", "inf"], "--t-end"),
    Case("t-end-huge", ["run", "paper-convex", "--t-end", "1e12"], "GiB"),
    Case("t-end-absurd", ["run", "paper-convex", "--t-end", "1e300"], "t_end"),
    Case("t-end-huge-delay-model", ["run", "paper-convex", "--t-end", "1e9", "--delay-model",
                                    "periodic:0.03,0.01,2"], "delay table"),
    Case("dt-zero", ["run", "paper-convex", "--dt", "0"], "dt"),
    Case("dt-negative", ["run", "paper-convex", "--dt", "-1"], "dt"),
    Case("dt-nan", ["run", "paper-convex", "--dt", "nan"], "dt"),
    Case("delay-nan", ["run", "paper-convex", "--delay", "nan"], "delay"),
    Case("delay-inf", ["run", "paper-convex", "--delay", "inf"], "delay"),
    Case("final-window-zero", ["run", "paper-convex", "--final-window", "0"], "--final-window"),
    Case("final-window-long", ["run", "paper-convex", "--final-window", "100"], "final_window"),
    Case("sigma-nan", ["run", "paper-convex", "--switch", "sat", "--sigma", "nan"], "sigma"),
    Case("sigma-with-sign", ["run", "paper-convex", "--sigma", "0.1"], "--switch sat"),
    Case("delay-with-periodic-model", ["run", "paper-convex", "--delay", "0.01", "--delay-model",
                                       "periodic:0.03,0.01,2"], "drop --delay"),
    Case("delay-model-short", ["run", "paper-convex", "--delay-model", "periodic:1,2"],
         "delay model"),
    Case("delay-model-kind", ["run", "paper-convex", "--delay-model", "bogus:1"], "delay model"),
    Case("delay-model-random-order", ["run", "paper-convex", "--delay-model",
                                      "random:0.1,0.01,1"], "d_min"),
    Case("delay-model-sampled-zero", ["run", "paper-convex", "--delay-model", "sampled:0"],
         "period"),
    Case("delay-model-sampled-nan", ["run", "paper-convex", "--delay-model", "sampled:nan"], ""),
    Case("delay-model-seed-fraction", ["run", "paper-convex", "--delay-model",
                                       "random:0.01,0.02,0.1,1.5"], "seed"),
    Case("out-is-a-file", ["run", S, "--out", "{w}/taken"], "--out",
         {S: BASE, "taken": "mine"}),
    Case("out-below-a-file", ["run", S, "--out", "{w}/taken/sub"], "--out",
         {S: BASE, "taken": "mine"}),
    Case("check-radius-nan", ["check", "paper-convex", "--radius", "nan"], "radius"),
    Case("check-radius-negative", ["check", "paper-convex", "--radius", "-1"], "radius"),
    Case("check-radius-inf", ["check", "paper-convex", "--radius", "inf"], "radius"),
    Case("check-samples-zero", ["check", "paper-convex", "--samples", "0"], "samples"),
    Case("check-samples-negative", ["check", "paper-convex", "--samples", "-5"], "samples"),
    Case("margin-refine-negative", ["margin", "paper-convex", "--refine", "-2"], "refine"),
    Case("margin-histories-negative", ["margin", "paper-convex", "--histories", "-1"],
         "histories"),
    Case("margin-grid-zero", ["margin", "paper-convex", "--grid", "0"], "grid"),
    Case("margin-d-max-nan", ["margin", "paper-convex", "--d-max", "nan"], "d-max"),
    Case("margin-d-max-negative", ["margin", "paper-convex", "--d-max", "-1"], "d-max"),
    Case("margin-radii-nan", ["margin", "paper-convex", "--radii", "nan"], "radii"),
    Case("margin-radii-negative", ["margin", "paper-convex", "--radii", "1,-1"], "radii"),
    Case("margin-tol-negative", ["margin", "paper-convex", "--tol-consensus", "-1"],
         "tol-consensus"),
    Case("margin-tol-nan", ["margin", "paper-convex", "--tol-ultimate", "nan"], "tol-ultimate"),
    Case("margin-histories-huge", ["margin", "paper-convex", "--histories", "1000000000"],
         "histories"),
    Case("margin-grid-huge", ["margin", "paper-convex", "--grid", "1000000000"], "GiB"),
    Case("margin-d-max-huge", ["margin", "paper-convex", "--d-max", "1e9", "--grid", "1",
                               "--histories", "0", "--radii", "1"], "GiB"),
    Case("check-samples-huge", ["check", "paper-convex", "--samples", "1000000000000"], "samples"),
    Case("margin-out-file", ["margin", S, "--out", "{w}/taken", "--radii", "1"], "--out",
         {S: BASE, "taken": "mine"}),
    Case("bound-sigmas-sign", ["bound", "paper-convex", "--delays", "0.01", "--sigmas", "0.1"],
         "--switch sat"),
    Case("bound-delays-nan", ["bound", "paper-convex", "--delays", "nan"], "delays"),
    Case("bound-delays-negative", ["bound", "paper-convex", "--delays", "-0.01"], "delays"),
    Case("bound-sigmas-zero", ["bound", "paper-convex", "--delays", "0.01", "--switch", "sat",
                               "--sigmas", "0"], "sigmas"),
    Case("bound-out-file", ["bound", S, "--delays", "0", "--out", "{w}/taken"], "--out",
         {S: BASE, "taken": "mine"}),
    Case("compare-unknown-controller", ["compare", S, "--controllers", "nosuch"], "nosuch",
         {S: BASE}),
    Case("compare-no-controller", ["compare", S, "--controllers", ","], "controllers",
         {S: BASE}),
    Case("compare-omega-nan", ["compare", S, "--time-varying", "nan"], "time-varying",
         {S: BASE}),
    Case("compare-time-varying-no-delay", ["compare", S, "--delays", "0", "--time-varying", "2"],
         "--time-varying", {S: BASE}),
    Case("sweep-sigma-with-sign", ["sweep", "w.toml", "--dry-run"], "sat",
         {"w.toml": sweep("delay", "sigma = [0.1, 0.2]"), S: BASE}),
    Case("compare-delays-negative", ["compare", S, "--delays", "-1"], "delays", {S: BASE}),
    Case("compare-out-file", ["compare", S, "--delays", "0", "--controllers", "sidt",
                              "--out", "{w}/taken"], "--out", {S: BASE, "taken": "mine"}),
    Case("reproduce-out-file", ["reproduce", "--out", "{w}/taken"], "--out", {"taken": "mine"}),
    Case("reproduce-dt-zero", ["reproduce", "--dt", "0", "--out", "{w}/r"], "dt"),
    # ---------------------------------------------------------------- scenario files
    Case("scenario-dir", ["run", "{w}/d.toml"], "directory", {"d.toml": "dir"}),
    Case("scenario-missing", ["run", "{w}/none.toml"], "does not exist"),
    Case("scenario-plain-dir", ["check", "{w}/folder"], "directory", {"folder": "dir"}),
    Case("scenario-not-utf8", ["run", S], "UTF-8", {S: b"name = \"\xff\xfe\"\n"}),
    Case("scenario-binary", ["run", S], "", {S: bytes(range(256))}),
    Case("scenario-empty", ["run", S], "network", {S: ""}),
    Case("t_end-string", ["run", S], "t_end", {S: scen("t_end", 't_end = "abc"')}),
    Case("t_end-bool", ["run", S], "t_end", {S: scen("t_end", "t_end = true")}),
    Case("t_end-list", ["run", S], "t_end", {S: scen("t_end", "t_end = [1.0]")}),
    Case("t_end-nan", ["run", S], "t_end", {S: scen("t_end", "t_end = nan")}),
    Case("t_end-huge", ["run", S], "t_end", {S: scen("t_end", "t_end = 1e300")}),
    Case("delay-string", ["run", S], "delay", {S: scen("value = 0.0", 'value = "0.1"')}),
    Case("delay-bool", ["run", S], "delay", {S: scen("value = 0.0", "value = true")}),
    Case("delay-table", ["run", S], "delay", {S: scen("value = 0.0", "value = {a = 1}")}),
    Case("dim-string", ["run", S], "dim", {S: scen("dim", 'dim = "1"')}),
    Case("dim-fraction", ["run", S], "dim", {S: scen("dim", "dim = 1.5")}),
    Case("dim-bool", ["run", S], "dim", {S: scen("dim", "dim = true")}),
    Case("dim-zero", ["run", S], "dim", {S: scen("dim", "dim = 0")}),
    Case("dim-huge", ["run", S], "GiB", {S: scen("dim", "dim = 1000000000")}),
    Case("theta-bool", ["run", S], "theta", {S: scen("theta", "theta = true")}),
    Case("theta-string", ["run", S], "theta", {S: scen("theta", 'theta = "0.1"')}),
    Case("eps-list", ["run", S], "eps", {S: scen("eps", "eps = [1.0]")}),
    Case("switch-number", ["run", S], "switch", {S: scen("k0", "k0 = 0.1\nswitch = 1")}),
    Case("costs-a-strings", ["run", S], "a", {S: scen("a = ", 'a = ["x", "y", "z"]')}),
    Case("costs-b-short", ["run", S], "b", {S: scen("b = ", "b = [1, 2]")}),
    Case("costs-kind-bool", ["run", S], "kind", {S: scen('kind = "quadratic-scalar"',
                                                          "kind = true")}),
    Case("laplacian-string", ["run", S], "laplacian",
         {S: scen("laplacian", 'laplacian = "abc"')}),
    Case("laplacian-ragged", ["run", S], "laplacian",
         {S: scen("laplacian", "laplacian = [[1, -1], [-1]]")}),
    Case("laplacian-strings", ["run", S], "laplacian",
         {S: scen("laplacian", 'laplacian = [["1", "-1"], ["-1", "1"]]')}),
    Case("edges-n-string", ["run", S], "n",
         {S: scen("laplacian", 'edges = [[0, 1], [1, 2]]\nn = "3"')}),
    Case("edges-endpoint-string", ["run", S], "edges",
         {S: scen("laplacian", 'edges = [[0, "a"], [1, 2]]\nn = 3')}),
    Case("edges-weight-string", ["run", S], "edges",
         {S: scen("laplacian", 'edges = [[0, 1, "w"], [1, 2]]\nn = 3')}),
    Case("edges-endpoint-bool", ["run", S], "edges",
         {S: scen("laplacian", "edges = [[0, true], [1, 2]]\nn = 3")}),
    Case("edges-n-huge", ["run", S], "n",
         {S: scen("laplacian", "edges = [[0, 1], [1, 2]]\nn = 1000000000000")}),
    Case("topology-n-string", ["run", S], "n",
         {S: scen("laplacian", 'topology = "ring"\nn = "3"')}),
    Case("topology-n-huge", ["run", S], "n",
         {S: scen("laplacian", 'topology = "ring"\nn = 1000000000000')}),
    Case("topology-unknown", ["run", S], "topology",
         {S: scen("laplacian", 'topology = "moebius"\nn = 3')}),
    Case("network-not-table", ["run", S], "network",
         {S: BASE.replace("[network]\nlaplacian = [[1, -1, 0], [-1, 2, -1], [0, -1, 1]]\n", "")
          .replace('name = "tiny"', 'name = "tiny"\nnetwork = 3')}),
    Case("plant-coefficient-string", ["run", S], "coefficient",
         {S: scen('kind = "single-integrator"', 'kind = "paper"\ncoefficient = "x"')}),
    Case("plant-linear-a-short", ["run", S], "a",
         {S: scen('kind = "single-integrator"', 'kind = "linear"\na = [1, 2]')}),
    # ---------------------------------------------------------------- expression models
    *[Case(f"expr-plant-{name}", ["run", S], fragment,
           {S: scen('kind = "single-integrator"', 'kind = "expression"\n' + lines)})
      for name, lines, fragment in [
          ("import", 'f = "__import__(\'os\').system(\'touch pwned\')"', "attribute access"),
          ("unknown-name", 'f = "os"', "plant.f: name 'os' is not a state or parameter "
                                       "(allowed: x)"),
          ("dunder", 'f = "x.__class__"', "attribute access"),
          ("call", 'f = "open(x)"', "function 'open' is not allowed"),
          ("param-short", 'f = "a*x"\n[plant.params]\na = [1, 2]',
           "plant.params.a must be a number or 3 numbers"),
          ("param-undeclared", 'f = "a*x"\n[plant.params]\nb = 1', "name 'a'"),
          ("f-list-length", 'f = ["x", "x"]', "plant.f has 2 expression(s) but the state has m = 1"),
          ("g-zero", 'f = "x"\ng = "b"\n[plant.params]\nb = [1, 0, 1]', "plant.g is 0 at node 1"),
          ("unknown-key", 'fx = "x"', "unknown key 'fx'"),
          ("no-f", 'g = "1"', "needs f"),
          ("f-number", "f = 3", "plant.f must be a string"),
          ("params-not-table", 'f = "x"\nparams = 3', "plant.params must be a table"),
      ]],
    *[Case(f"expr-costs-{name}", ["run", S], fragment,
           {S: BASE.replace('kind = "quadratic-scalar"\ndim = 1\na = [1, 1, 1]\nb = [1, 2, 3]',
                            'kind = "expression"\ndim = 1\n' + lines)})
      for name, lines, fragment in [
          ("tower", 'phi = "9**9**9"', "costs.phi: a constant exponent must be a number"),
          ("fstring", "phi = \"f'{x}'\"", "f-string"),
          ("lambda", 'phi = "(lambda: 0)()"', "lambda"),
          ("megabyte", 'phi = "' + "x" * 1_000_000 + '"', "characters"),
          ("parens", 'phi = "' + "(" * 100_000 + "x" + ")" * 100_000 + '"', "characters"),
          ("grad-length", 'phi = "x**2"\ngrad = ["2*x", "0"]', "costs.grad has 2 expression(s)"),
          ("complex", 'phi = "sqrt(-1)*x"', "complex or infinite"),
          ("no-phi", 'grad = "2*x"', "needs phi"),
      ]],
    Case("sweep-unknown-model-param", ["sweep", "w.toml", "--dry-run"],
         "only expression models have named parameters",
         {"w.toml": sweep("delay", '"costs.c" = [1.0, 2.0]'), S: BASE}),
    Case("history-string", ["run", S], "history",
         {S: scen("value = [1.0", 'value = "abc"')}),
    Case("history-short", ["run", S], "history", {S: scen("value = [1.0", "value = [1.0, 2.0]")}),
    Case("history-input-number", ["run", S], "input",
         {S: scen('kind = "constant"', 'kind = "constant"\ninput = 1')}),
    Case("method-number", ["run", S], "method", {S: scen("dt", "dt = 0.001\nmethod = 4")}),
    Case("dt-string", ["run", S], "dt", {S: scen("dt", 'dt = "a"')}),
    Case("save-dt-bool", ["run", S], "save_dt", {S: scen("dt", "dt = 0.001\nsave_dt = true")}),
    Case("kinks-number", ["run", S], "kinks", {S: scen("dt", "dt = 0.001\nkinks = 3")}),
    Case("name-number", ["run", S], "name", {S: scen("name", "name = 5")}),
    Case("costs-unbounded", ["run", S], "bounded below", {S: scen("a = ", "a = [-1, -1, -1]")}),
    Case("periodic-d0-string", ["run", S], "d0",
         {S: scen("value = 0.0", 'kind = "periodic"\nd0 = "a"\namplitude = 0.001\nomega = 1')}),
    Case("actuator-string", ["run", S], "actuator", {S: scen("value = 0.0", 'actuator = "x"')}),
    Case("edge-delay-string", ["run", S], "edge", {S: scen("value = 0.0", 'edge = "x"')}),
    Case("edge-delay-node-outside", ["run", S], "outside",
         {S: scen("value = 0.0", "edge = [[0, 9, 0.01]]")}),
    Case("random-delay-hold-tiny", ["run", S], "hold",
         {S: scen("value = 0.0", 'kind = "piecewise-random"\nd_min = 0.01\nd_max = 0.02\n'
                                 'hold = 1e-300')}),
    Case("sampled-period-tiny", ["run", S], "period",
         {S: scen("value = 0.0", 'kind = "sampled"\nperiod = 1e-300')}),
    # ---------------------------------------------------------------- sweep files
    Case("sweep-file-dir", ["sweep", "{w}/d.toml", "--dry-run"], "directory", {"d.toml": "dir"}),
    Case("sweep-file-not-utf8", ["sweep", "w.toml", "--dry-run"], "UTF-8",
         {"w.toml": b"[sweep]\nname = \"\xff\"\n"}),
    Case("sweep-scenario-number", ["sweep", "w.toml", "--dry-run"], "scenario",
         {"w.toml": sweep("scenario", "scenario = 5")}),
    Case("sweep-scenario-missing", ["sweep", "w.toml", "--dry-run"], "does not exist",
         {"w.toml": sweep("scenario", 'scenario = "../none.toml"')}),
    Case("sweep-scenario-not-utf8", ["sweep", "w.toml", "--dry-run"], "UTF-8",
         {"w.toml": SWEEP, S: b"name = \"\xff\"\n"}),
    Case("sweep-delay-bool", ["sweep", "w.toml", "--dry-run"], "delay",
         {"w.toml": sweep("delay", "delay = [true, false]"), S: BASE}),
    Case("sweep-history-bools", ["sweep", "w.toml", "--dry-run"], "history",
         {"w.toml": sweep("delay", "history = [[true, false, true], [1.0, 0.0, -1.0]]"),
          S: BASE}),
    Case("sweep-billion-runs", ["sweep", "w.toml", "--dry-run"], "runs",
         {"w.toml": sweep("delay", "delay = {start = 0, stop = 0.1, num = 1000}\n"
                          "theta = {start = 0.1, stop = 1, num = 1000}\n"
                          "k0 = {start = 0.1, stop = 1, num = 1000}"), S: BASE}),
    Case("sweep-huge-axis", ["sweep", "w.toml", "--dry-run"], "num",
         {"w.toml": sweep("delay", "delay = {start = 0, stop = 0.1, num = 100000000000}"),
          S: BASE}),
    Case("sweep-step-tiny", ["sweep", "w.toml", "--dry-run"], "step",
         {"w.toml": sweep("delay", "delay = {start = 0, stop = 1, step = 1e-300}"), S: BASE}),
    Case("sweep-t_end-huge", ["sweep", "w.toml", "--dry-run"], "t_end",
         {"w.toml": sweep("t_end", "t_end = 1e300"), S: BASE}),
    Case("sweep-workers-huge", ["sweep", "w.toml", "--store", "{w}/s.sqlite", "--workers",
                                "100000"], "--workers", {"w.toml": SWEEP, S: BASE}),
    Case("sweep-store-missing-dir", ["sweep", "w.toml", "--store", "{w}/no/such/s.sqlite"],
         "--store", {"w.toml": SWEEP, S: BASE}),
    Case("sweep-store-dir", ["sweep", "w.toml", "--store", "{w}/d"], "--store",
         {"w.toml": SWEEP, S: BASE, "d": "dir"}),
    Case("sweep-store-not-sidt", ["sweep", "w.toml", "--store", "{w}/mine.sqlite"],
         "not a sidt", {"w.toml": SWEEP, S: BASE, "mine.sqlite": _sqlite_other}),
    Case("sweep-store-garbage", ["sweep", "w.toml", "--store", "{w}/junk.sqlite"],
         "SQLite", {"w.toml": SWEEP, S: BASE, "junk.sqlite": b"\x00garbage" * 100}),
    # ---------------------------------------------------------------- stores
    Case("report-missing", ["sweep-report", "{w}/none.sqlite"], "does not exist"),
    Case("report-dir", ["sweep-report", "{w}/d"], "directory", {"d": "dir"}),
    Case("report-garbage", ["sweep-report", "{w}/junk.sqlite"], "SQLite",
         {"junk.sqlite": b"\x00garbage" * 100}),
    Case("report-text", ["sweep-report", "{w}/notes.sqlite"], "SQLite",
         {"notes.sqlite": "just some text\n" * 50}),
    Case("report-not-sidt", ["sweep-report", "{w}/mine.sqlite"], "not a sidt",
         {"mine.sqlite": _sqlite_other}),
    Case("report-empty-file", ["sweep-report", "{w}/empty.sqlite"], "not a sidt",
         {"empty.sqlite": b""}),
]


def _fingerprint(root: Path) -> dict[str, tuple]:
    """Every path under ``root`` with its kind, size, mtime and content hash."""
    out = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        if p.is_dir():
            out[rel] = ("dir",)
        else:
            data = p.read_bytes()
            out[rel] = ("file", len(data), p.stat().st_mtime_ns, hashlib.sha256(data).hexdigest())
    return out


def _make(work: Path, files: dict[str, object]) -> None:
    for name, content in files.items():
        path = work / name
        if content == "dir":
            path.mkdir()
        elif callable(content):
            content(path)
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)


def assert_one_line_error(err: str, fragment: str) -> None:
    """The contract of a user error on stderr: one line, ``sidt: error:``, no traceback."""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("sidt: error:"), err
    assert "Traceback" not in err
    assert fragment in lines[0], (fragment, err)


@pytest.fixture
def work(tmp_path, monkeypatch):
    w = tmp_path / "work"
    w.mkdir()
    monkeypatch.chdir(w)
    return w


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_cli_input(case: Case, work: Path, capsys):
    _make(work, case.files)
    root = work.parent
    before = _fingerprint(root)
    argv = [a.replace("{w}", str(work)) for a in case.argv]
    try:
        rc = main(argv)
    except SystemExit as exc:   # argparse errors
        rc = exc.code
    cap = capsys.readouterr()
    assert rc == 2, (cap.out, cap.err)
    assert_one_line_error(cap.err, case.fragment)
    assert _fingerprint(root) == before


def test_enough_hostile_inputs():
    assert len(CASES) + len(API_CASES) >= 60


# -------------------------------------------------------------------- the Python API
def _net():
    return sidt.Network.from_edges(3, [(0, 1), (1, 2)])


API_CASES: list[tuple[str, Callable[[], object], str]] = [
    ("from_edges-n-string", lambda: sidt.Network.from_edges("3", [(0, 1)]), "n"),
    ("from_edges-edges-string", lambda: sidt.Network.from_edges(3, "abc"), "edges"),
    ("from_edges-endpoint-float", lambda: sidt.Network.from_edges(3, [(0, 1.5), (1, 2)]), "edge"),
    ("from_edges-endpoint-none", lambda: sidt.Network.from_edges(3, [(0, None), (1, 2)]), "edge"),
    ("from_edges-huge-n", lambda: sidt.Network.from_edges(10**12, [(0, 1)]), "n"),
    ("from_laplacian-string", lambda: sidt.Network.from_laplacian("x"), "laplacian"),
    ("from_adjacency-dict", lambda: sidt.Network.from_adjacency({"a": 1}), "adjacency"),
    ("paper-coefficient-string", lambda: sidt.plants.paper(3, "a"), "coefficient"),
    ("linear-a-dict", lambda: sidt.plants.linear(3, {"a": 1}), "a"),
    ("quadratic_scalar-a-string", lambda: sidt.costs.quadratic_scalar(3, a="x", b=0.0), "a"),
    ("quadratic_scalar-dim-string", lambda: sidt.costs.quadratic_scalar(3, 1.0, 0.0, dim="1"), "dim"),
    ("table2-c-list-of-str", lambda: sidt.costs.table2(3, 1.0, ["a", "b", "c"]), "c"),
    ("quadratic-Q-string", lambda: sidt.costs.quadratic(3, "Q"), "Q"),
    ("history-string", lambda: sidt.History.constant("abc"), "history"),
    ("history-samples-string", lambda: sidt.History.from_samples("t", [1.0]), "times"),
    ("periodic-string", lambda: sidt.delays.TimeVaryingDelay.periodic("a", 0.1, 1.0), "d0"),
    ("sampled-negative", lambda: sidt.delays.SampledDelay(-1.0, 0.0), "period"),
    ("simulate-not-a-problem", lambda: sidt.simulate("paper-convex"), "Problem"),
    ("simulate-dt-string", lambda: sidt.simulate(sidt.scenarios.load("paper-convex"), dt="a"),
     "dt"),
    ("simulate-save-times-string",
     lambda: sidt.simulate(sidt.scenarios.load("paper-convex", t_end=0.02, final_window=0.01),
                           save_times="ab"), "save_times"),
    ("load-unknown-override", lambda: sidt.scenarios.load("paper-convex", bogus=1), "bogus"),
    ("load-unknown-scenario", lambda: sidt.scenarios.load("no-such"), "unknown scenario"),
    ("problem-from-dict-not-dict", lambda: sidt.config.problem_from_dict([1, 2]), "table"),
    ("from_networkx-string", lambda: sidt.Network.from_networkx("x"), "networkx"),
    ("margin-radius-string", lambda: sidt.analysis.delay_margin(_tiny(), "a"), "radius"),
    ("margin-refine-negative", lambda: sidt.analysis.delay_margin(_tiny(), 1.0, refine=-2),
     "refine"),
    ("check-radius-nan", lambda: sidt.analysis.check_conditions(_tiny(), float("nan")), "radius"),
    ("check-samples-zero", lambda: sidt.analysis.check_conditions(_tiny(), 1.0, n_samples=0),
     "n_samples"),
    ("bound-delays-string", lambda: sidt.analysis.bound_scan(_tiny(), ["a"]), "delays[0]"),
    ("bound-sigmas-sign", lambda: sidt.analysis.bound_scan(_tiny(), [0.0], sigmas=[0.1]), "sat"),
    ("compare-delays-string",
     lambda: _compare()(_tiny(), ["sidt"], ["x"]), "delays[0]"),
    ("tolerances-string", lambda: sidt.analysis.Tolerances("a"), "consensus"),
    ("ball-n-random-string",
     lambda: sidt.analysis.ball_histories(np.array([0.0]), 3, 1.0, n_random="a"), "n_random"),
    ("to_netcdf-directory", lambda: sidt.simulate(_tiny()).to_netcdf("."), "directory"),
    ("time-varying-d_max-string",
     lambda: sidt.delays.TimeVaryingDelay(lambda t: t, "x"), "d_max"),
    ("constant-delay-string", lambda: sidt.delays.ConstantDelay("x"), "delay"),
    ("load_toml-number", lambda: sidt.config.load_toml(5), "path"),
    ("plot-missing-folder",
     lambda: _plots().plot_result(sidt.simulate(_tiny()), "no/such/x.png"), "folder"),
    ("with-t_end-string", lambda: _tiny().with_(t_end="abc"), "t_end"),
    ("problem-costs-not-costs", lambda: sidt.Problem(_tiny().network, _tiny().plant, 3.0), "costs must be"),
    ("with-controller-string", lambda: _tiny().with_(controller="sidt"), "controller must be"),
    ("with-name-number", lambda: _tiny().with_(name=3), "name must be a string"),
    ("solver-kinks-list", lambda: sidt.SolverOptions(kinks=["step"]), "solver.kinks"),
    ("problem-from-dict-costs-list",
     lambda: sidt.config.problem_from_dict({"network": {"laplacian": [[1, -1], [-1, 1]]},
                                             "costs": [1]}), "costs"),
]


#: cases that fail in files outside this change (reported, not hidden)
def _tiny():
    return sidt.config.problem_from_dict(tomllib.loads(BASE))


def _compare():
    from sidt.analysis.compare import compare

    return compare


def _plots():
    import sidt.plots

    return sidt.plots


@pytest.mark.parametrize("make, frag", [
    pytest.param(make, frag, id=name) for name, make, frag in API_CASES])
def test_hostile_api_input(make, frag, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(sidt.ConfigError) as info:
        make()
    assert frag in str(info.value)
    assert "\n" not in str(info.value)
    assert list(tmp_path.iterdir()) == []


# -------------------------------------------------------------------- real processes
@pytest.mark.parametrize("argv, files, fragment", [
    (["run", S], {S: b"name = \"\xff\"\n"}, "UTF-8"),
    (["run", S, "--out", "taken"], {S: BASE, "taken": "mine"}, "--out"),
    (["check", "paper-convex", "--radius", "nan"], {}, "radius"),
    (["sweep-report", "junk.sqlite"], {"junk.sqlite": b"\x00garbage" * 100}, "SQLite"),
], ids=["not-utf8", "out-file", "radius-nan", "corrupt-store"])
def test_hostile_input_in_a_real_process(argv, files, fragment, work):
    _make(work, files)
    before = _fingerprint(work.parent)
    proc = subprocess.run([sys.executable, "-m", "sidt.cli", *argv], capture_output=True,
                          text=True, cwd=work, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert_one_line_error(proc.stderr, fragment)
    assert _fingerprint(work.parent) == before


def test_a_failing_write_is_one_line(work, capsys, monkeypatch):
    """A file system error while writing (disk full) names the file, in one line."""
    import errno

    (work / S).write_text(BASE)

    def full(self, *_args, **_kw):
        raise OSError(errno.ENOSPC, "No space left on device", str(self))

    monkeypatch.setattr(Path, "write_text", full)
    assert main(["bound", S, "--delays", "0", "--out", "o"]) == 2
    assert_one_line_error(capsys.readouterr().err, "No space left on device")
