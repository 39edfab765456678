"""Faults a real LIGGGHTS run cannot be made to produce on demand, provoked with a fake binary
(a shell script standing in for liggghts): a segfault, NaN and runaway energies, a hang that
must be killed with its children. Plus the CLI's handling of a missing binary."""

import json
import stat
import time

import pytest

from packcli.dem.render import render
from packcli.dem.runner import execute
from packcli.dem.setup import build_setup


def _fake(tmp_path, body):
    p = tmp_path / "fake-liggghts"
    p.write_text("#!/bin/sh\n" + body + "\n")
    p.chmod(p.stat().st_mode | stat.S_IEXEC)
    return str(p)


@pytest.fixture
def rendered(dem_case):
    return render(build_setup(dem_case, "0:1", "fill", resolution="quick"), "fake")


def test_segfault_is_a_crash(tmp_path, monkeypatch, rendered):
    monkeypatch.setenv("PACKCLI_LIGGGHTS", _fake(tmp_path, 'echo "LIGGGHTS (Version fake)"; kill -SEGV $$'))
    st = execute(rendered, tmp_path / "runs")
    assert st.failure == "crashed" and "SIGSEGV" in st.message


def test_nan_energy_is_an_explosion(tmp_path, monkeypatch, rendered):
    monkeypatch.setenv("PACKCLI_LIGGGHTS", _fake(tmp_path, 'echo "PACKCLI chunk fill 100 nan 10 0"; echo "PACKCLI done"'))
    st = execute(rendered, tmp_path / "runs")
    assert st.failure == "exploded" and "nan" in st.message.lower()


def test_runaway_energy_is_an_explosion(tmp_path, monkeypatch, rendered):
    monkeypatch.setenv("PACKCLI_LIGGGHTS", _fake(tmp_path, 'echo "PACKCLI chunk fill 100 1.0e+30 10 0"; echo "PACKCLI done"'))
    st = execute(rendered, tmp_path / "runs")
    assert st.failure == "exploded"


def test_a_run_gaining_energy_is_killed_when_it_passes_the_budget_not_at_its_cap(tmp_path, monkeypatch, dem_case):
    """The 1:7 bed of docs/results/paper-3g-adhesion-beds.csv gained energy tap after tap for five
    taps (~17 of its 39 min) under the old limit; the runner now stops a run at the chunk whose kinetic
    energy is more than the powder can have (energy_budget) and calls it exploded."""
    from packcli.dem.energy_budget import energy_budget_of_meta

    rendered = render(build_setup(dem_case, "1:1", "tap", resolution="quick"), "fake")
    budget = energy_budget_of_meta(rendered.meta)
    assert budget.per_tap_j > 0
    under, over = 0.5 * budget.limit("tap3"), 1.5 * budget.limit("tap3")
    monkeypatch.setenv("PACKCLI_LIGGGHTS", _fake(tmp_path, f'echo "PACKCLI chunk tap3 100 {under:.6g} 10 0"; sleep 1; '
                                                  f'echo "PACKCLI chunk tap3 200 {over:.6g} 10 0"; sleep 300'))
    t0 = time.monotonic()
    st = execute(rendered, tmp_path / "runs", timeout_s=120)
    assert time.monotonic() - t0 < 30
    assert st.failure == "exploded" and "tap3" in st.message and "step 200" in st.message
    assert "can have (its potential energy as inserted plus what 3 taps put in)" in st.message


def test_hang_is_killed_with_its_children(tmp_path, monkeypatch, rendered):
    marker = tmp_path / "child.pid"
    monkeypatch.setenv("PACKCLI_LIGGGHTS", _fake(tmp_path, f"sleep 300 & echo $! > {marker}; wait"))
    t0 = time.monotonic()
    st = execute(rendered, tmp_path / "runs", timeout_s=1.0)
    assert st.failure == "timeout" and time.monotonic() - t0 < 10
    child = int(marker.read_text())
    time.sleep(0.3)
    assert not _alive(child)


def _alive(pid: int) -> bool:
    """True if the process runs (a zombie waiting for its reaper counts as dead)."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            state = next(l for l in fh if l.startswith("State:"))
    except (FileNotFoundError, ProcessLookupError):
        return False
    return " Z " not in state and "zombie" not in state


def test_deck_without_end_marker_is_not_finished(tmp_path, monkeypatch, rendered):
    monkeypatch.setenv("PACKCLI_LIGGGHTS", _fake(tmp_path, 'echo "PACKCLI chunk fill 100 1e-20 10 0"'))
    st = execute(rendered, tmp_path / "runs")
    assert st.status == "failed" and "did not reach its end" in st.message


def test_a_missing_binary_is_retried_next_time(tmp_path, monkeypatch, rendered):
    monkeypatch.setenv("PACKCLI_LIGGGHTS", str(tmp_path / "nonexistent"))
    first = execute(rendered, tmp_path / "runs")
    assert first.failure == "binary_missing"
    monkeypatch.setenv("PACKCLI_LIGGGHTS", _fake(tmp_path, 'echo "PACKCLI done"'))
    second = execute(rendered, tmp_path / "runs")
    assert not second.cached and second.status == "finished"


def test_cli_run_reports_missing_binary(tmp_path, monkeypatch, runner):
    from conftest import DEM_CASE
    from packcli.cli import main

    out = tmp_path / "run"
    res = runner.invoke(main, ["render", str(DEM_CASE), "--experiment", "fill", "--mixture", "1:1", "--resolution",
                               "quick", "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "dt =" in res.output and "Rayleigh" in res.output  # the scaling is printed
    monkeypatch.setenv("PACKCLI_LIGGGHTS", "no-such-liggghts")
    res = runner.invoke(main, ["run", str(out), "--quiet"])
    assert res.exit_code == 1
    assert "binary_missing" in res.output
    st = json.loads((out / "status.json").read_text())
    assert st["failure"] == "binary_missing" and st["result"] == {}


def test_a_timeout_recorded_without_its_limit_is_run_again():
    """A status written before the limit was recorded (timeout_s None) cannot say whether the new
    limit is longer: it runs again, as every timeout did then (tests/test_timeouts.py: real runs)."""
    from packcli.dem.runner import RunStatus, reused_status

    old = RunStatus("r", "failed", failure="timeout")
    assert not reused_status(old, 1.0)
    assert reused_status(RunStatus("r", "failed", failure="timeout", timeout_s=3600.0), 3600.0)
    assert not reused_status(RunStatus("r", "failed", failure="timeout", timeout_s=3600.0), 7200.0)


def test_a_crash_recorded_before_the_interrupted_class_is_read_as_one_if_liggghts_caught_a_signal(tmp_path):
    """Before the interrupted class, a LIGGGHTS that caught SIGTERM from outside (it writes a forced
    restart and quits with status 0) was recorded as crashed, "the deck did not reach its end", and
    stood. Such a record reads as interrupted, and runs again; a crash without that line stands."""
    from packcli.dem.runner import RunStatus, load_status, reused_status

    for name, tail, failure in (("caught", "SIGINT/SIGTERM caught - Writing restart on next occasion and quitting "
                                           "after that.\nWARNING: Forced restart written\n", "interrupted"),
                                ("plain", "Loop time of 0.1 on 1 procs for 380 steps with 909 atoms\n", "crashed")):
        folder = tmp_path / name
        folder.mkdir()
        (folder / "stdout.txt").write_text("LIGGGHTS (Version x)\n" + "x" * 70000 + "\n" + tail)
        (folder / "status.json").write_text(RunStatus("r", "failed", failure="crashed",
                                                      message="the deck did not reach its end").to_json())
        st = load_status(folder)
        assert st.failure == failure
        assert reused_status(st, 3600.0) == (failure == "crashed")
