"""`swarm bench` talks: a line with the estimated time before each benchmark starts, `--only
NAME` runs one, an unknown name is one line with the closest name and exit code 2."""

from __future__ import annotations

import subprocess
import sys

import pytest

from swarm import bench
from swarm.cli import main


def test_every_benchmark_has_an_estimate_for_both_modes():
    for name in bench.BENCHMARKS:
        for quick in (True, False):
            assert isinstance(bench.estimate_s(name, quick), (int, float)), (name, quick)
    assert set(bench.SECONDS) == set(bench.BENCHMARKS)  # no estimate left for a benchmark that is gone


def test_quick_estimates_of_the_default_set_fit_in_two_minutes():
    assert sum(bench.estimate_s(n, True) for n in bench.default_names()) < 120


@pytest.mark.parametrize("flag", [["--only"], []])
def test_a_misspelt_benchmark_is_one_line_with_the_closest_name(capsys, flag):
    assert main(["bench", *flag, "tick_procesess"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    assert err.startswith("swarm: error: unknown benchmark 'tick_procesess'; did you mean 'tick_processes'?")


def test_a_name_far_from_every_benchmark_gets_no_guess(capsys):
    assert main(["bench", "--only", "zzz"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "did you mean" not in err and "known: transports" in err


def test_only_runs_that_one_benchmark_after_a_line_with_its_estimate(monkeypatch, capsys):
    calls = []

    def fake(quick: bool) -> list[dict]:
        # the progress line is out before the measurement starts
        seen = capsys.readouterr()
        calls.append(("fake", quick, seen.err))
        return [{"N": 1, "rate/s": 2.5}]

    def other(quick: bool) -> list[dict]:
        calls.append(("other", quick, ""))
        return []

    monkeypatch.setattr(bench, "BENCHMARKS", {"fake": fake, "other": other})
    monkeypatch.setattr(bench, "SECONDS", {"fake": (7, 70), "other": (1, 1)})
    assert main(["bench", "--only", "fake", "--quick"]) == 0
    assert [c[:2] for c in calls] == [("fake", True)]
    assert "[1/1] fake: about 7 s ..." in calls[0][2]
    out = capsys.readouterr()
    assert "== fake (" in out.out and "2.5" in out.out  # the table on stdout
    assert "[1/1] fake: done in" in out.err and "swarm bench --quick: done in" in out.err


def test_without_quick_the_full_estimate_and_minutes_past_90_s(monkeypatch, capsys):
    monkeypatch.setattr(bench, "BENCHMARKS", {"a": lambda q: [], "b": lambda q: []})
    monkeypatch.setattr(bench, "SECONDS", {"a": (1, 100), "b": (1, 20)})
    assert main(["bench"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "swarm bench: 2 benchmarks, about 2.0 min in all"
    assert err[1] == "[1/2] a: about 1.7 min ..." and err[3] == "[2/2] b: about 20 s ..."


def test_only_and_names_together_is_a_user_error(capsys):
    assert main(["bench", "--only", "render", "matcher"]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 1


@pytest.mark.slow
def test_a_real_benchmark_runs_from_the_command_line():
    # the cheapest real row, end to end (its scenario overrides still validate)
    r = subprocess.run([sys.executable, "-m", "swarm.cli", "bench", "--only", "inprocess_vs_mpe", "--quick"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "[1/1] inprocess_vs_mpe: about" in r.stderr and "== inprocess_vs_mpe (" in r.stdout
