"""Starting sidt loads only what a command uses: ``import sidt`` and ``sidt --help`` load
neither numpy nor numba (their wall time is measured by benchmarks/bench_startup.py)."""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("numpy", "numba", "scipy", "matplotlib", "xarray", "distributed", "pandas")


def _loaded(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code + "\nimport json, sys\nprint(json.dumps("
                          f"{{m: m in sys.modules for m in {HEAVY!r}}}))"],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_sidt_loads_no_heavy_module():
    assert not any(_loaded("import sidt").values())


def test_help_loads_no_heavy_module():
    got = _loaded("import contextlib, io, sys\nfrom sidt.cli import main\nsys.argv = ['sidt', "
                  "'--help']\nwith contextlib.redirect_stdout(io.StringIO()):\n"
                  "    try:\n        main()\n    except SystemExit:\n        pass")
    assert not any(got.values()), got


def test_names_load_when_used():
    got = _loaded("import sidt\nassert callable(sidt.simulate) and sidt.Problem\n"
                  "import sidt.simulate\nassert callable(sidt.simulate)")
    assert got["numpy"] and got["numba"]
    assert not got["matplotlib"] and not got["distributed"]


def test_run_of_a_paper_example_loads_no_scipy_optimize_or_plotting():
    """A warm ``sidt run`` of a scalar problem finds x* without scipy.optimize (whose import
    alone costs a third of a second) and draws nothing unless asked."""
    code = ("import contextlib, io, sys\nfrom sidt.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    assert main(['run', 'paper-nonconvex', '--t-end', '0.5', "
            "'--final-window', '0.1', '--json']) == 0\n"
            "import json\nprint(json.dumps({m: m in sys.modules for m in "
            "('scipy.optimize', 'scipy.stats', 'matplotlib', 'xarray')}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert not any(json.loads(out.stdout.strip().splitlines()[-1]).values()), out.stdout


def test_console_script_returns_the_command_status_and_freezes_the_heap(monkeypatch, capsys):
    import gc

    from sidt import cli

    frozen = []
    monkeypatch.setattr(gc, "freeze", lambda: frozen.append(True))
    monkeypatch.setattr(sys, "argv", ["sidt", "list", "--json"])
    assert cli.console() == 0
    assert frozen == [True]
    assert json.loads(capsys.readouterr().out)
    monkeypatch.setattr(sys, "argv", ["sidt", "run", "no-such-scenario"])
    assert cli.console() == 2
    assert frozen == [True, True]
