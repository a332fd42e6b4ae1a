"""Starting sidt loads only what a command uses: ``import sidt`` and ``sidt --help`` load
neither numpy nor numba (their wall time is measured by benchmarks/bench_compile.py)."""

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
