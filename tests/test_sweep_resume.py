"""Nothing lost: kill a real sweep mid-run (SIGINT, SIGTERM, SIGKILL), start it again, and count
what is recomputed; two sweeps on one case at once."""

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import liggghts_pids_in

pytestmark = pytest.mark.liggghts

ARGS = ["--experiments", "tap", "--mixtures", "1:0,0:1,1:1", "--resolution", "quick", "--replicates", "2",
        "--jobs", "1", "--quiet"]


def _ignore_sigint():
    # what a background job of a script (make test &, a CI step) inherits: Python then installs no
    # KeyboardInterrupt of its own, and a sweep that relied on it ran on through Ctrl-C to the end
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _sweep(case, *extra):
    return subprocess.Popen([sys.executable, "-m", "packcli.cli", "sweep", str(case), *ARGS, *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_ignore_sigint)


def _runs_dir(case):
    return Path(case) / "results" / "dem" / "baseline" / "quick" / "runs"


def _wait_for(pred, timeout=120):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.1)
    return False


def _finished(case):
    d = _runs_dir(case)
    return sorted(p.name for p in d.iterdir() if not p.name.startswith(".") and (p / "status.json").exists()) \
        if d.exists() else []


def _partials(case):
    d = _runs_dir(case)
    return [p for p in d.iterdir() if p.name.endswith(".partial")] if d.exists() else []


@pytest.fixture
def case(tmp_path, liggghts):
    from conftest import DEM_CASE

    dst = tmp_path / "case"
    shutil.copytree(DEM_CASE, dst)
    return dst


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_killed_sweep_resumes_without_recomputing_finished_runs(case, sig):
    p = _sweep(case)
    # kill it while a run is under way and at least one has finished
    assert _wait_for(lambda: len(_finished(case)) >= 1 and _partials(case)), "sweep made no progress"
    done_before = set(_finished(case))
    p.send_signal(sig)
    t0 = time.monotonic()
    p.wait(timeout=60)
    assert time.monotonic() - t0 < 15  # at once: queued runs cancelled, the running one killed
    if sig != signal.SIGKILL:
        # the sweep stopped its LIGGGHTS runs on the way out
        assert _wait_for(lambda: not liggghts_pids_in(_runs_dir(case)), timeout=10)
        assert "Traceback" not in p.stderr.read()
    # a half-written run is never taken as finished
    for part in _partials(case):
        assert not (_runs_dir(case) / part.name[1:-len(".partial")] / "status.json").exists()
    q = _sweep(case)
    out, err = q.communicate(timeout=600)
    assert q.returncode == 0, err
    manifest = json.loads((_runs_dir(case).parent / "manifest.json").read_text())
    cached = {r["run_id"] for r in manifest["runs"] if r["cached"]}
    assert cached == done_before  # every finished run reused, nothing else
    assert len(manifest["runs"]) == 6 and all(r["status"] == "finished" for r in manifest["runs"])
    assert not _partials(case)
    assert not liggghts_pids_in(_runs_dir(case))  # an orphan of the SIGKILLed sweep was killed too


def test_second_sweep_on_the_same_case_refuses(case):
    p = _sweep(case)
    assert _wait_for(lambda: _partials(case) or _finished(case))
    q = _sweep(case)
    out, err = q.communicate(timeout=60)
    assert q.returncode == 1
    assert "another sweep is running" in err and len(err.strip().splitlines()) == 1
    p.wait(timeout=600)
    assert p.returncode == 0
