"""A run folder is data a user may have been sent: packcli run checks its deck against the digest
recorded at render time and against the command allow-list, validates meta.json, reruns in place
cleanly, and leaves no status and no LIGGGHTS behind when it is stopped."""

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from packcli.cli import main

from conftest import DEM_CASE, dem_case_copy, liggghts_pids_in, one_line_error


def _render(runner, out, experiment="fill", mixture="1:0", case=DEM_CASE):
    res = runner.invoke(main, ["render", str(case), "--experiment", experiment, "--mixture", mixture,
                               "--resolution", "quick", "-o", str(out)])
    assert res.exit_code == 0, res.stderr
    return out


def _one_line_error(res, code=2):
    return one_line_error(res.exit_code, res.stderr, code)


def _nothing_ran(folder: Path):
    return not any((folder / n).exists() for n in ("status.json", "stdout.txt", "log.liggghts", "fill.dump"))


# ---------------------------------------------------------------- tampered decks
def test_run_refuses_a_deck_with_shell_added(runner, tmp_path):
    folder = _render(runner, tmp_path / "r")
    marker = tmp_path / "pwned"
    deck = folder / "in.deck"
    deck.write_text(f"shell touch {marker}\n" + deck.read_text())
    line = _one_line_error(runner.invoke(main, ["run", str(folder)]))
    assert "differ from what packcli rendered" in line and "--allow-edited-deck" in line
    # the flag lifts the digest check, never the command check
    line = _one_line_error(runner.invoke(main, ["run", str(folder), "--allow-edited-deck"]))
    assert "in.deck: line 1: command 'shell'" in line
    assert not marker.exists() and _nothing_ran(folder)


def test_a_recomputed_digest_does_not_let_a_command_through(runner, tmp_path):
    from packcli.dem.render import content_digest

    folder = _render(runner, tmp_path / "r")
    marker = tmp_path / "pwned"
    text = (folder / "in.deck").read_text().replace("run 1\n", f'run 1\nif "1 > 0" then "shell touch {marker}"\n', 1)
    (folder / "in.deck").write_text(text)
    meta = json.loads((folder / "meta.json").read_text())
    meta["digest"] = content_digest({"in.deck": text.encode()}, meta["liggghts_version"])
    (folder / "meta.json").write_text(json.dumps(meta))
    line = _one_line_error(runner.invoke(main, ["run", str(folder)]))
    assert "command 'shell'" in line and not marker.exists() and _nothing_ran(folder)


def test_an_edited_deck_runs_only_when_the_user_says_so(runner, tmp_path, liggghts):
    folder = _render(runner, tmp_path / "r")
    deck = folder / "in.deck"
    deck.write_text(deck.read_text().replace("# packcli deck", "# edited by hand; packcli deck", 1))
    _one_line_error(runner.invoke(main, ["run", str(folder), "--quiet"]))
    assert _nothing_ran(folder)
    res = runner.invoke(main, ["run", str(folder), "--quiet", "--allow-edited-deck"])
    assert res.exit_code == 0, res.stderr
    assert json.loads((folder / "status.json").read_text())["status"] == "finished"


@pytest.mark.parametrize("edit, expect", [
    (lambda m: [m], "meta.json: must be a JSON object"),
    (lambda m: {k: v for k, v in m.items() if k != "geometry"}, "meta.json: geometry: must be a JSON object"),
    (lambda m: {**m, "experiment": "pour"}, "meta.json: experiment: unknown experiment 'pour'"),
    (lambda m: {**m, "experiment": "tap", "protocol": {"taps": 1e12}}, "protocol.taps: 1e+12 is outside 1..10000"),
    (lambda m: {**m, "experiment": "tap", "protocol": {"taps": 2.5}}, "protocol.taps: must be a whole number"),
    (lambda m: {**m, "geometry": {**m["geometry"], "container_radius_m": 0.0}}, "geometry.container_radius_m: 0 is"),
    (lambda m: {**m, "max_chunks": "many"}, "max_chunks: must be a finite number"),
    (lambda m: {**m, "inputs": ["in.deck", "../../etc/passwd"]}, "inputs: must list the run's input files"),
    (lambda m: {**m, "run_id": "../x"}, "run_id: missing or not a run_id packcli writes"),
])
def test_a_hostile_meta_json_is_one_line(runner, tmp_path, edit, expect):
    folder = _render(runner, tmp_path / "r")
    meta = json.loads((folder / "meta.json").read_text())
    (folder / "meta.json").write_text(json.dumps(edit(meta)))
    t0 = time.monotonic()
    for cmd in ("run", "analyse"):
        line = _one_line_error(runner.invoke(main, [cmd, str(folder)]))
        assert expect in line, line
    assert time.monotonic() - t0 < 10  # nothing allocated for 1e12 taps
    assert _nothing_ran(folder)


# ---------------------------------------------------------------- rerun in place, stop, fail
def test_a_tap_folder_reruns_in_place(runner, tmp_path, liggghts):
    folder = _render(runner, tmp_path / "r", "tap")
    for args in ([], ["--force"], ["--force"]):  # taps.dump was appended to: "10 frames for 5 taps"
        res = runner.invoke(main, ["run", str(folder), "--quiet", "--json", *args])
        assert res.exit_code == 0, res.stdout + res.stderr
        st = json.loads(res.stdout)
        assert st["status"] == "finished" and not st["cached"]
        assert 0.5 < st["result"]["tap_pf"] < 0.75
    # without --force a finished folder is not run again
    assert json.loads(runner.invoke(main, ["run", str(folder), "--json"]).stdout)["cached"]
    assert not list(folder.glob("*.tmp*"))


def test_a_failed_forced_rerun_keeps_no_old_result(runner, tmp_path, liggghts):
    folder = _render(runner, tmp_path / "r", "tap")
    assert runner.invoke(main, ["run", str(folder), "--quiet"]).exit_code == 0
    assert (folder / "result.json").exists()
    res = runner.invoke(main, ["run", str(folder), "--quiet", "--force", "--timeout", "0.3", "--json"])
    assert res.exit_code == 1
    assert json.loads(res.stdout)["failure"] == "timeout"
    assert not (folder / "result.json").exists()
    line = _one_line_error(runner.invoke(main, ["analyse", str(folder)]), code=1)
    assert "ended as failed (timeout" in line


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # what a background job of a script inherits


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_stopped_run_leaves_no_status_and_no_liggghts(runner, tmp_path, liggghts, sig):
    # a bed tapped 20 times, not the case's 3: LIGGGHTS runs ~6 s, not ~1.5, so a poll descheduled
    # on a loaded machine still finds it running (with 3 taps it once found it as it ended)
    case = dem_case_copy(tmp_path / "case", {"taps = 3\n": "taps = 20\n"})
    folder = _render(runner, tmp_path / "r", "tap", "1:0", case=case)
    assert runner.invoke(main, ["run", str(folder), "--quiet"]).exit_code == 0  # a finished run to force over
    p = subprocess.Popen([sys.executable, "-m", "packcli.cli", "run", str(folder), "--force", "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_ignore_sigint)
    t0 = time.monotonic()
    while not liggghts_pids_in(folder) and time.monotonic() - t0 < 60:
        time.sleep(0.05)
    assert liggghts_pids_in(folder), "LIGGGHTS never started"
    assert not (folder / "status.json").exists()  # cleared before the run, so a stopped run is not "finished"
    p.send_signal(sig)
    p.wait(timeout=30)
    assert p.returncode != 0 and "Traceback" not in p.stderr.read()
    t1 = time.monotonic()
    while liggghts_pids_in(folder) and time.monotonic() - t1 < 10:
        time.sleep(0.05)
    assert not liggghts_pids_in(folder)
    assert not (folder / "status.json").exists() and not (folder / "result.json").exists()
    # the next run is a real one, not the old numbers as cached
    res = runner.invoke(main, ["run", str(folder), "--quiet", "--json"])
    assert res.exit_code == 0 and not json.loads(res.stdout)["cached"]


# ---------------------------------------------------------------- options
@pytest.mark.parametrize("value", ["nan", "0", "-5", "inf", "1e99", "soon"])
def test_timeout_must_be_a_real_limit(runner, tmp_path, value):
    folder = _render(runner, tmp_path / "r")
    line = _one_line_error(runner.invoke(main, ["run", str(folder), "--timeout", value]))
    assert "--timeout" in line
    assert _nothing_ran(folder)
    line = _one_line_error(runner.invoke(main, ["sweep", str(DEM_CASE), "--timeout", value]))
    assert "--timeout" in line


def test_a_directory_in_place_of_an_output_is_one_line(runner, tmp_path):
    folder = _render(runner, tmp_path / "r")
    (folder / "stdout.txt").mkdir()
    line = _one_line_error(runner.invoke(main, ["run", str(folder)]))
    assert "stdout.txt: is a directory where a run writes" in line
    shutil.rmtree(folder / "stdout.txt")
