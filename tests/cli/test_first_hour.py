"""The first hour (issue 27, part B): files only with --out and one ``wrote PATH`` line per
file, the verdict next to the status, four significant digits, --help with an example,
progress on a terminal only, names that cannot leave --out."""

from __future__ import annotations

import json
import re
import sys

import pytest

from sidt.cli import _build_parser, main

from .test_hostile import BASE, scen

SUBCOMMANDS = ["run", "reproduce", "margin", "bound", "check", "compare", "sweep",
               "sweep-report", "list"]
QUICK = {
    "margin": ["--radii", "1", "--histories", "0", "--grid", "1", "--refine", "0"],
    "bound": ["--delays", "0,0.002"],
    "compare": ["--controllers", "sidt", "--delays", "0"],
}


@pytest.fixture
def work(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(BASE)
    return tmp_path


@pytest.mark.parametrize("command", sorted(QUICK))
def test_analysis_commands_write_nothing_without_out(command, work, capsys):
    assert main([command, "s.toml", *QUICK[command], "--json"]) == 0
    assert sorted(p.name for p in work.iterdir()) == ["s.toml"]
    assert "wrote" not in capsys.readouterr().err


@pytest.mark.parametrize("command", sorted(QUICK))
def test_out_writes_and_reports_each_file(command, work, capsys):
    assert main([command, "s.toml", *QUICK[command], "--out", "o"]) == 0
    wrote = [ln[len("wrote "):] for ln in capsys.readouterr().err.splitlines()
             if ln.startswith("wrote ")]
    files = sorted(str(p.relative_to(work)) for p in (work / "o").iterdir())
    assert sorted(wrote) == files
    assert any(f.endswith(".svg") for f in files) and any(f.endswith(".json") for f in files)


def test_a_scenario_name_cannot_leave_out(work, capsys):
    (work / "s.toml").write_text(scen("name", 'name = "../../escaped/x"'))
    (work / "inner").mkdir()
    assert main(["bound", "s.toml", "--delays", "0", "--out", "inner/o"]) == 0
    out = work / "inner" / "o"
    outside = [p for p in work.rglob("*") if p.is_file() and out not in p.parents
               and p != work / "s.toml"]
    assert outside == []
    assert sorted(p.name for p in (work / "inner" / "o").iterdir()) == [
        "bound-escaped_x.json", "bound-escaped_x.png", "bound-escaped_x.svg"]


def test_run_reports_the_verdict_to_four_digits(work, capsys):
    assert main(["run", "paper-convex", "--t-end", "2", "--final-window", "1"]) == 0
    out = capsys.readouterr().out
    lines = dict(re.split(r"\s+", ln, maxsplit=1) for ln in out.strip().splitlines())
    assert lines["status"] == "success"
    assert lines["converged"] == "False" and "optimality gap" in lines["verdict"]
    assert "sigma" not in lines                     # the sign law has no boundary layer
    for key in ("consensus_error", "final_spread", "optimality_gap", "ultimate_bound"):
        digits = re.sub(r"[^0-9]", "", lines[key].split("e")[0]).lstrip("0")
        assert len(digits) <= 4, (key, lines[key])
    assert main(["run", "paper-convex", "--t-end", "2", "--final-window", "1", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["converged"] is False and summary["verdict"] == lines["verdict"]


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_help_describes_the_positional_argument_and_gives_an_example(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = capsys.readouterr().out
    assert "example: sidt " + command in text
    positional = text.split("positional arguments:")[1].split("options:")[0] \
        if "positional arguments:" in text else ""
    if command not in ("reproduce", "list"):
        entry = positional.strip().splitlines()
        assert len(entry) >= 1 and len(" ".join(entry).split()) > 3, text


def test_progress_only_on_a_terminal(work, capsys, monkeypatch):
    args = _build_parser().parse_args(["bound", "s.toml", "--delays", "0"])
    from sidt import cli

    assert not cli._progress_on(args)               # pytest's stderr is not a terminal
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert cli._progress_on(args)
    assert not cli._progress_on(_build_parser().parse_args(
        ["bound", "s.toml", "--delays", "0", "--no-progress"]))
    with cli._Progress(True, "bound", 2) as bar:     # renders without error
        bar.note("step one")
        bar.note("step two")
