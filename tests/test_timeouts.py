"""The wall-clock limit per run (--timeout) in every command that runs LIGGGHTS, and what a run it
killed means to the next command: the same limit would kill it again after the same wait (the
paper case's psd_width probe hit the default hour, and every diagnose ran it for another hour),
so it stands until a longer limit is given. Real runs of the test case, killed early."""

import json
import shutil

import pytest

from packcli.cli import main

from conftest import DEM_CASE, one_line_error

# LIGGGHTS alone takes about half a second to start (the cost probe's start-up here): a limit
# of 0.1 s kills every run, whatever the machine
KILLING_LIMIT = "0.1"


@pytest.fixture
def case(tmp_path):
    d = tmp_path / "case"
    shutil.copytree(DEM_CASE, d)
    (d / "bed.csv").write_text("mixture,observable,value,uncertainty\n0:1,bulk_pf,0.60,0.01\n")
    return d


def _statuses(case):
    return [json.loads(p.read_text()) for p in sorted((case / "results").rglob("status.json"))]


def _sweep(runner, case, *options):
    return runner.invoke(main, ["sweep", str(case), "--experiments", "fill", "--mixtures", "0:1", "--resolution",
                                "quick", "--replicates", "1", "--quiet", *options])


@pytest.mark.liggghts
def test_a_run_killed_by_its_limit_runs_again_only_under_a_longer_one(runner, case, liggghts):
    res = _sweep(runner, case, "--timeout", KILLING_LIMIT)
    assert res.exit_code == 1 and "1 failed" in res.stdout, res.output
    (st,) = _statuses(case)
    assert st["failure"] == "timeout" and st["timeout_s"] == float(KILLING_LIMIT)
    assert "a longer --timeout runs it again" in st["message"]
    status_file = next((case / "results").rglob("status.json"))
    written = status_file.stat().st_mtime_ns

    # the same limit: the recorded failure stands, nothing runs
    res = _sweep(runner, case, "--timeout", KILLING_LIMIT)
    assert "1 runs (1 cached), 1 failed" in res.stdout, res.output
    assert status_file.stat().st_mtime_ns == written
    res = _sweep(runner, case, "--timeout", KILLING_LIMIT, "--dry-run", "--json")
    assert res.exit_code == 0, res.output
    assert [(r["cached"], r["timed_out"]) for r in json.loads(res.stdout)["runs"]] == [(True, True)], res.output
    res = _sweep(runner, case, "--timeout", KILLING_LIMIT, "--dry-run")
    assert "0 to run (1 done, 1 of them killed by a --timeout no longer than this one" in res.stdout, res.output

    # a longer one: the run is tried again, and this time it gives its number
    res = _sweep(runner, case, "--timeout", "600", "--dry-run", "--json")
    assert [r["cached"] for r in json.loads(res.stdout)["runs"]] == [False], res.output
    res = _sweep(runner, case, "--timeout", "600")
    assert res.exit_code == 0 and "1 runs (0 cached), 0 failed" in res.stdout, res.output
    (st,) = _statuses(case)
    assert st["status"] == "finished" and st["timeout_s"] == 600.0
    assert 0.45 < st["result"]["bulk_pf"] < 0.64  # a poured bed of one size (random loose to close)


@pytest.mark.liggghts
@pytest.mark.parametrize("command", [
    ["diagnose", "--measurements", "{case}/bed.csv", "--candidates", "cohesion", "--max-replicates", "1"],
    ["calibrate", "--measurements", "{case}/bed.csv", "--add", "cohesion", "--on", "bulk_pf", "--max-evals", "3"],
    ["synth", "--truth", "baseline", "--observables", "bulk_pf", "--mixtures", "0:1", "-o", "{case}/synth.csv"],
])
def test_every_command_that_runs_liggghts_runs_it_under_the_given_limit(runner, case, liggghts, command):
    args = [a.replace("{case}", str(case)) for a in command]
    res = runner.invoke(main, [args[0], str(case), *args[1:], "--timeout", KILLING_LIMIT])
    line = one_line_error(res.exit_code, res.stderr, code=1)
    assert "timeout" in line, line
    statuses = _statuses(case)
    assert statuses and all(st["failure"] == "timeout" and st["timeout_s"] == float(KILLING_LIMIT)
                            for st in statuses), statuses
    assert not (case / "synth.csv").exists()


@pytest.mark.parametrize("command", ["diagnose", "calibrate", "synth"])
@pytest.mark.parametrize("value", ["nan", "0", "-5", "1e99", "soon"])
def test_a_limit_that_is_no_limit_is_refused_before_anything_runs(runner, case, command, value):
    extra = {"calibrate": ["--add", "cohesion", "--on", "bulk_pf"], "synth": ["--truth", "baseline", "-o",
                                                                                str(case / "synth.csv")]}
    res = runner.invoke(main, [command, str(case), *extra.get(command, []), "--timeout", value])
    assert "--timeout" in one_line_error(res.exit_code, res.stderr)
    assert not (case / "results").exists() and not (case / "synth.csv").exists()
