"""Run one rendered deck with the real LIGGGHTS binary, in its own folder, and record what
happened (ASE's write_input / execute / read_results, pyiron's explicit status).

* The folder is named by the content hash of the run (deck, meshes, LIGGGHTS version); a run
  that finished is not run again unless ``force``.
* The run happens in ``.<run_id>.partial`` and is renamed into place only when ``status.json``
  is written, so a killed sweep never leaves a half-written run that looks finished.
* Status classes: ``finished``; ``not_settled`` (the settle gate of a stage a number is read
  from never closed within the time cap: a result state, not a number; a stage nothing is read
  from that did not close it, such as a tap between dumped taps, is listed in
  ``stages_not_settled`` of a finished run); ``failed`` with a failure class — ``binary_missing``,
  ``crashed`` (non-zero exit, signal or an ``ERROR`` line), ``lost_atoms``, ``exploded`` (NaN
  or a kinetic energy the powder cannot have: energy_budget; the run is killed at that chunk),
  ``timeout`` (wall clock; the whole process group is killed),
  ``truncated_dump`` (output unreadable), ``unphysical`` (a dump or a number from it that fails a
  physical check: packcli.analysis.checks), ``no_flow`` (a funnel that arched over), ``no_heap``
  (the powder ran off the plate or spread flat), ``heap_at_funnel`` (the heap grew up to the tip),
  ``interrupted`` (LIGGGHTS itself was sent SIGINT, SIGTERM or SIGHUP by something other than
  packcli: it writes a forced restart and quits with status 0 on SIGINT/SIGTERM; not an outcome
  of the run, so the next sweep runs it again, like a missing binary).
  Only ``finished`` runs give numbers.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import signal
import subprocess
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..errors import InputError, PackcliError, ReadError, SetupError
from ..fileio import CONFIG_CAP, dumps, read_regular, write_text
from . import RUN_TIMEOUT_S
from .deck_check import check_deck
from .energy_budget import EnergyBudget, energy_budget_of_meta
from .profile import Profile
from .run_folder import INPUT_CAP, PID_FILE, RESULT_FILE, STATUS_FILE

_CHUNK = re.compile(r"^PACKCLI chunk (\S+) (\d+) (\S+) (\d+)", re.M)
_MARK = re.compile(r"^PACKCLI (settled|not_settled) (\S+) (\d+) (\S+)", re.M)
# LIGGGHTS' own signal handler (signal_handling.cpp): "SIGINT/SIGTERM caught - Writing restart on
# next occasion and quitting after that."; SIGHUP it does not catch (the process dies of it)
_CAUGHT_SIGNAL = re.compile(r"^\s*(Second )?SIGINT/SIGTERM caught", re.M)
STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
INTERRUPTED_MESSAGE = ("LIGGGHTS was stopped by a signal from outside packcli (SIGINT, SIGTERM or SIGHUP; on the "
                       "first two it writes restart_forced_*.data and quits): the next sweep runs it again")
NO_END_MESSAGE = "the deck did not reach its end"
STDOUT_TAIL_BYTES = 1 << 16  # where LIGGGHTS' line about a caught signal is, near the end of its output
# LIGGGHTS' summary of every `run` command: its CPU loop time, steps and atoms
_LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", re.M)


@dataclass
class RunStatus:
    run_id: str
    status: str  # finished | not_settled | failed
    failure: str | None = None
    message: str = ""
    returncode: int | None = None
    wall_time_s: float = 0.0
    cached: bool = False
    stages_settled: list = field(default_factory=list)
    stages_not_settled: list = field(default_factory=list)
    # the work done, from LIGGGHTS' own loop summaries (what cost forecasts are checked against)
    steps: int = 0
    particle_steps: float = 0.0
    loop_time_s: float = 0.0
    stage_chunks: dict = field(default_factory=dict)  # settle stage -> chunks it ran
    whitelist_warnings: list = field(default_factory=list)
    log_tail: list = field(default_factory=list)
    result: dict = field(default_factory=dict)
    folder: str = ""
    timeout_s: float | None = None  # the wall-clock limit it ran under (None: recorded before it was kept)
    analysis_version: int | None = None  # the read_results.version its result came from

    @property
    def ok(self) -> bool:
        return self.status == "finished"

    def to_json(self) -> str:
        return dumps(asdict(self))


def load_status(folder: Path) -> RunStatus | None:
    """The recorded status of a run folder; None when there is none or it is garbled (the run is
    then done again). A status.json that is not a regular file is refused."""
    p = Path(folder) / STATUS_FILE
    if not (p.exists() or p.is_symlink()):
        return None
    raw = read_regular(p, CONFIG_CAP)
    try:
        st = RunStatus(**json.loads(raw))
    except (ValueError, TypeError, RecursionError):
        return None
    if st.status not in ("finished", "not_settled", "failed") or not isinstance(st.result, dict):
        return None
    if st.failure == "crashed" and st.message == NO_END_MESSAGE and _caught_signal(Path(folder) / "stdout.txt"):
        # recorded before the interrupted class existed: a caught SIGINT/SIGTERM read as a crash
        st.failure, st.message = "interrupted", INTERRUPTED_MESSAGE
    return st


def _caught_signal(stdout_file: Path) -> bool:
    """Whether LIGGGHTS' output (its last STDOUT_TAIL_BYTES) says it caught SIGINT or SIGTERM."""
    try:
        if stdout_file.is_symlink() or not stdout_file.is_file():
            return False
        with open(stdout_file, "rb") as fh:
            fh.seek(max(0, stdout_file.stat().st_size - STDOUT_TAIL_BYTES))
            return bool(_CAUGHT_SIGNAL.search(fh.read().decode("ascii", errors="replace")))
    except OSError:
        return False


def reused_status(old: RunStatus | None, timeout_s: float) -> bool:
    """Whether a run's recorded status stands instead of running its deck again under a limit of
    ``timeout_s``: every outcome of the run itself does; a missing binary never does; a timeout
    only while the new limit is no longer than the one that killed it (the same limit would kill
    it again, after the same hour: raise --timeout to try it again)."""
    if old is None or old.failure in ("binary_missing", "interrupted"):
        return False
    if old.failure == "timeout":
        return old.timeout_s is not None and timeout_s <= old.timeout_s
    return True


def what_runs_ended_in(statuses) -> str:
    """Why runs gave no number, in a few words: each failure class with its count and the first
    such run's message ("2 x timeout (killed after 0.5 s ...)")."""
    first: dict = {}
    count: dict = {}
    for st in statuses:
        if st.ok:
            continue
        key = st.failure or st.status
        count[key] = count.get(key, 0) + 1
        first.setdefault(key, st.message)
    return "; ".join(f"{n} x {key}" + (f" ({first[key]})" if first[key] else "") for key, n in
                     sorted(count.items(), key=lambda kv: -kv[1])) or "no run"


def _tail(text: str, n: int = 25) -> list[str]:
    return text.splitlines()[-n:]


def classify(stdout: str, returncode: int | None, budget: EnergyBudget) -> tuple[str, str | None, str]:
    """(status, failure, message) from what LIGGGHTS printed and its exit code."""
    err = re.search(r"^ERROR.*$", stdout, re.M)
    if err and "Lost atoms" in err.group(0):
        return "failed", "lost_atoms", err.group(0)
    for m in _CHUNK.finditer(stdout):
        runaway = chunk_runaway(m, budget)
        if runaway:
            return "failed", "exploded", runaway
    if re.search(r"^\s*\d+\s+\d+\s+(-?nan|inf)", stdout, re.M | re.I):
        return "failed", "exploded", "NaN in the thermo output"
    if returncode is None:  # packcli's own limit: its SIGTERM is caught by LIGGGHTS as any other
        return "failed", "timeout", "killed on the wall-clock limit"
    if _CAUGHT_SIGNAL.search(stdout) or -returncode in STOP_SIGNALS:
        return "failed", "interrupted", INTERRUPTED_MESSAGE
    if err:
        return "failed", "crashed", err.group(0)
    if returncode < 0:
        return "failed", "crashed", f"killed by signal {signal.Signals(-returncode).name}"
    if returncode != 0:
        return "failed", "crashed", f"exit status {returncode}"
    if "PACKCLI done" not in stdout:
        return "failed", "crashed", NO_END_MESSAGE
    if _MARK.search(stdout) and any(m.group(1) == "not_settled" for m in _MARK.finditer(stdout)):
        stages = [m.group(2) for m in _MARK.finditer(stdout) if m.group(1) == "not_settled"]
        return "not_settled", None, not_settled_message(stages)
    return "finished", None, ""


def chunk_runaway(m: re.Match, budget: EnergyBudget) -> str | None:
    """Why a PACKCLI chunk line's kinetic energy is no physical one (NaN, inf, or more than the
    powder can have by then: energy_budget), or None."""
    ke = m.group(3).lower()
    if "nan" in ke or "inf" in ke:
        return f"kinetic energy {m.group(3)} in stage {m.group(1)} at step {m.group(2)}"
    try:
        value = float(ke)
    except ValueError:
        return None
    excess = budget.excess(m.group(1), value)
    return f"{excess} (step {m.group(2)})" if excess else None


def not_settled_message(stages) -> str:
    return f"did not settle within the time cap: {', '.join(stages)}"


def _kill_orphan(partial: Path):
    """Kill the process group recorded in an interrupted run's folder, if it still runs there."""
    try:
        pid = int((partial / PID_FILE).read_text().split()[0])
        cwd = os.readlink(f"/proc/{pid}/cwd")
    except (OSError, ValueError, IndexError):
        return
    if Path(cwd.replace(" (deleted)", "")).name != partial.name:
        return  # the pid was reused by an unrelated process
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _kill_group(proc: subprocess.Popen):
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    try:
        proc.wait(timeout=3)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()


class Interrupted(PackcliError):
    """The run was stopped from outside (Ctrl-C, SIGTERM, a cancelled sweep): no status is
    written, its .partial folder stays, and the next sweep redoes it from scratch."""


def run_in_folder(folder: Path, run_id: str, *, profile: Profile, timeout_s: float, budget: EnergyBudget,
                  on_progress=None, cancel=None) -> RunStatus:
    """Run ``in.deck`` in ``folder`` (which already holds every input file) and classify. A run
    whose kinetic energy leaves ``budget`` is killed then, not at its cap: it is exploded."""
    folder = Path(folder)
    if not (isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s) and timeout_s > 0):
        raise InputError(f"must be a positive number of seconds (got {timeout_s!r})", field="--timeout")
    st = RunStatus(run_id, "failed", folder=str(folder), timeout_s=float(timeout_s))
    t0 = time.monotonic()
    deck = folder / "in.deck"
    try:
        check_deck(read_regular(deck, INPUT_CAP).decode("ascii"), file=str(deck))
    except UnicodeDecodeError:
        raise InputError("holds bytes that are not ASCII (packcli's decks are ASCII)", file=str(deck)) from None
    try:
        argv = profile.argv()
    except SetupError as exc:
        st.failure, st.message = "binary_missing", str(exc)
        return st
    out_path = folder / "stdout.txt"
    with open(out_path, "wb") as out:
        try:
            proc = subprocess.Popen(argv, cwd=folder, stdout=out, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, env=profile.env(), start_new_session=True)
        except OSError as exc:
            st.failure, st.message = "binary_missing", f"cannot start {argv[0]}: {exc}"
            return st
        (folder / PID_FILE).write_text(f"{proc.pid}\n")
        rc = None
        seen = 0
        try:
            while True:
                try:
                    rc = proc.wait(timeout=0.25)
                    break
                except subprocess.TimeoutExpired:
                    pass
                if time.monotonic() - t0 > timeout_s:
                    _kill_group(proc)
                    rc = None
                    break
                if cancel is not None and cancel.is_set():
                    _kill_group(proc)
                    raise Interrupted(f"{run_id}: interrupted")
                chunks, seen = _new_chunks(out_path, seen)
                for m in chunks:
                    if on_progress is not None:
                        on_progress(run_id, m.group(1), int(m.group(2)), _energy(m.group(3)))
                if any(chunk_runaway(m, budget) for m in chunks):
                    _kill_group(proc)  # classify names the chunk; the rest of its cap would be wasted
                    rc = None
                    break
        except BaseException:
            _kill_group(proc)  # Ctrl-C or a killed sweep: never leave LIGGGHTS running
            raise
    if cancel is not None and cancel.is_set():
        # LIGGGHTS ended as the sweep was stopped: record nothing after a Ctrl-C
        raise Interrupted(f"{run_id}: interrupted")
    stdout = out_path.read_text(errors="replace")
    st.returncode = rc
    st.status, st.failure, st.message = classify(stdout, rc, budget)
    if st.failure == "timeout":
        st.message = (f"killed after {timeout_s:g} s of wall-clock time (the whole process group); "
                      "a longer --timeout runs it again")
    st.stages_settled = [m.group(2) for m in _MARK.finditer(stdout) if m.group(1) == "settled"]
    st.stages_not_settled = [m.group(2) for m in _MARK.finditer(stdout) if m.group(1) == "not_settled"]
    st.steps, st.particle_steps, st.loop_time_s = work_done(stdout)
    st.stage_chunks = stage_chunks(stdout)
    st.whitelist_warnings = sorted(set(re.findall(r"^.*not located in any whitelist.*$", stdout, re.M)))
    st.log_tail = _tail(stdout)
    st.wall_time_s = time.monotonic() - t0
    return st


def work_done(stdout: str) -> tuple[int, float, float]:
    """(steps, particle-steps, loop seconds) summed over the `run` commands LIGGGHTS finished."""
    steps = particle_steps = loop_s = 0
    for m in _LOOP.finditer(stdout):
        try:
            t = float(m.group(1))
        except ValueError:
            continue
        if math.isfinite(t) and t >= 0:
            steps += int(m.group(3))
            particle_steps += int(m.group(3)) * int(m.group(4))
            loop_s += t
    return steps, float(particle_steps), loop_s


def stage_chunks(stdout: str) -> dict:
    """How many settle chunks each stage ran (the settle gate prints one line per chunk)."""
    out: dict = {}
    for stage, _, _ in chunk_energies(stdout):
        out[stage] = out.get(stage, 0) + 1
    return out


def stage_ends(stdout: str) -> dict:
    """Each settle stage's end as LIGGGHTS printed it: stage -> (``settled`` or ``not_settled``,
    its translational kinetic energy in J then; NaN where it printed no number)."""
    return {m.group(2): (m.group(1), _energy(m.group(4))) for m in _MARK.finditer(stdout)}


def chunk_energies(stdout: str) -> list[tuple[str, int, float]]:
    """(stage, step, translational kinetic energy in J) of every settle chunk LIGGGHTS printed
    (NaN where it printed no number)."""
    return [(m.group(1), int(m.group(2)), _energy(m.group(3))) for m in _CHUNK.finditer(stdout)]


def collect(st: RunStatus, folder: Path, meta: dict, read_results) -> RunStatus:
    """Read a finished run's results; an unreadable output or a physical no-result (no flow)
    turns the run into a failure with its class, never into a number."""
    if read_results is None or st.status not in ("finished", "not_settled"):
        return st
    st.analysis_version = getattr(read_results, "version", None)
    if st.status == "not_settled" and unsettled_unread(st, meta, read_results):
        many = len(st.stages_not_settled) > 1
        st.status, st.message = "finished", (f"{', '.join(st.stages_not_settled)} did not come to rest within "
                                             f"{'their caps' if many else 'its cap'}; the next stage went on from "
                                             f"{'each' if many else 'it'} (no number is read there)")
    if st.status == "not_settled":
        # an arched funnel can keep jiggling (cohesive contacts) and never close its gate: look
        # whether it is a no-flow outcome; an unsettled run never gives a number either way
        try:
            read_results(Path(folder), meta)
        except PackcliError as exc:
            if getattr(exc, "failure", None) == "no_flow":
                st.status, st.failure = "failed", "no_flow"
                st.message = f"{exc} (and still moving when the time cap ended it)"
                st.result = getattr(exc, "result", {}) or {}
        except Exception:
            pass
        return st
    try:
        st.result = read_results(Path(folder), meta)
        write_text(Path(folder) / RESULT_FILE, dumps(st.result))
    except ReadError as exc:  # unreadable (truncated_dump) or failing a physical check (unphysical)
        st.status, st.failure, st.message = "failed", getattr(exc, "failure", "truncated_dump"), str(exc)
    except PackcliError as exc:  # a physical outcome reported by the analysis, e.g. no flow
        st.status, st.failure, st.message = "failed", getattr(exc, "failure", "analysis_failed"), str(exc)
        st.result = getattr(exc, "result", {}) or {}
    return st


def unsettled_unread(st: RunStatus, meta: dict, read_results) -> bool:
    """Whether a run's stages that did not come to rest are all ones no number is read from
    (read_results.stages_measured: the experiment says which stages it reads)."""
    measured = getattr(read_results, "stages_measured", None)
    if measured is None or not st.stages_not_settled:
        return False
    try:
        return not set(st.stages_not_settled) & set(measured(meta))
    except (KeyError, TypeError):
        return False


def _link_dumps(src, dst):
    if str(src).endswith(".dump"):
        try:
            return os.link(src, dst)
        except OSError:
            pass
    return shutil.copy2(src, dst)


def adoptable(rendered, runs_dir: Path, sources) -> Path | None:
    """The finished run folder among ``sources`` (other models' run folders) that a sweep would
    take for ``rendered`` instead of running it, or None (nothing is written). A run id is a digest
    of the run's input files (the deck, its meshes), and those are compared byte for byte besides;
    a candidate folder holding anything but regular files and folders is passed over."""
    final = Path(runs_dir) / rendered.run_id
    if final.exists() or final.is_symlink():
        return None
    for src in sources:
        cand = Path(src) / rendered.run_id
        if cand == final or cand.is_symlink() or not cand.is_dir():
            continue
        st = load_status(cand)
        if st is None or st.status != "finished":
            continue
        inside = list(cand.rglob("*"))
        if any(p.is_symlink() or not (p.is_file() or p.is_dir()) for p in inside):
            continue
        if any(not (cand / name).is_file() or (cand / name).read_bytes() != rendered.files[name]
               for name in rendered.meta["inputs"]):
            continue
        return cand
    return None


def adopt_finished(rendered, runs_dir: Path, sources) -> bool:
    """Take a finished run of the same deck from another model's run folder instead of running it
    again (diagnose's probes, a sweep of the model file and calibrate's evaluations often render
    the same decks under other names; ``adoptable`` says which). The dumps are hard-linked where
    the file system allows (a finished run's dumps are never written again), every other file
    copied, and meta.json is this model's; the copy lands under a hidden name and is renamed, so it
    appears whole or not at all. True if a run was adopted."""
    cand = adoptable(rendered, runs_dir, sources)
    if cand is None:
        return False
    final = Path(runs_dir) / rendered.run_id
    staging = Path(runs_dir) / f".{rendered.run_id}.adopting"
    shutil.rmtree(staging, ignore_errors=True)
    Path(runs_dir).mkdir(parents=True, exist_ok=True)
    shutil.copytree(cand, staging, copy_function=_link_dumps)
    (staging / "meta.json").write_bytes(rendered.files["meta.json"])
    os.replace(staging, final)
    return True


def execute(rendered, base: Path, *, profile: Profile | None = None, timeout_s: float = RUN_TIMEOUT_S,
            force: bool = False, read_results=None, on_progress=None,
            cancel=None) -> RunStatus:
    """Run ``rendered`` (a RenderedRun) under ``base`` and return its status (cached if done)."""
    base = Path(base)
    final = base / rendered.run_id
    old = load_status(final)
    if not force and reused_status(old, timeout_s):
        if (read_results is not None and old.analysis_version != getattr(read_results, "version", None)
                and (old.status in ("finished", "not_settled") or decided_by_analysis(old))):
            old = _read_again(as_run_ended(old), final, rendered.meta, read_results)
        old.cached = True
        old.folder = str(final)
        return old
    profile = profile or Profile.from_env(rendered.setup.mpi)
    if cancel is not None and cancel.is_set():
        raise Interrupted(f"{rendered.run_id}: interrupted before it started")
    partial = base / f".{rendered.run_id}.partial"
    if partial.exists():
        _kill_orphan(partial)  # a sweep killed with SIGKILL leaves its LIGGGHTS running
        shutil.rmtree(partial)
    partial.mkdir(parents=True)
    for name, content in rendered.files.items():
        (partial / name).write_bytes(content)
    st = run_in_folder(partial, rendered.run_id, profile=profile, timeout_s=timeout_s,
                       budget=energy_budget_of_meta(rendered.meta),
                       on_progress=on_progress, cancel=cancel)
    st = collect(st, partial, rendered.meta, read_results)
    return _finish(st, partial, final)


def decided_by_analysis(st: RunStatus) -> bool:
    """Whether a failed run's failure came from reading its dumps (a check, no flow, no heap), not
    from LIGGGHTS: collect stamps the analysis version only on runs LIGGGHTS ended by itself."""
    return st.status == "failed" and st.analysis_version is not None


def as_run_ended(st: RunStatus) -> RunStatus:
    """A run's status as LIGGGHTS left it, before any analysis: a failure the analysis decided is
    taken back (the stages' record says whether it ended finished or not_settled)."""
    if not decided_by_analysis(st):
        return st
    if st.stages_not_settled:
        st.status, st.message = "not_settled", not_settled_message(st.stages_not_settled)
    else:
        st.status, st.message = "finished", ""
    st.failure, st.result = None, {}
    return st


def _read_again(st: RunStatus, folder: Path, meta: dict, read_results) -> RunStatus:
    """A finished (or unsettled, or failed by the analysis) run whose numbers came from another
    version of the analysis, read again from its dumps (the deck and the dumps are the same; only
    what packcli makes of them changed), and recorded so: its status.json and result.json
    rewritten, or, should the dumps fail the analysis now, its failure recorded and its old
    result removed."""
    st = collect(st, folder, meta, read_results)
    if not st.ok:
        (folder / RESULT_FILE).unlink(missing_ok=True)
    write_text(folder / STATUS_FILE, st.to_json())
    return st


def _finish(st: RunStatus, partial: Path, final: Path) -> RunStatus:
    st.folder = str(final)
    write_text(partial / STATUS_FILE, st.to_json())
    if final.exists():
        shutil.rmtree(final)
    os.replace(partial, final)
    return st


def _new_chunks(out_path: Path, seen: int) -> tuple[list, int]:
    """The PACKCLI chunk lines LIGGGHTS wrote past byte ``seen`` (whole lines only), and the new
    offset."""
    try:
        with open(out_path, "rb") as fh:
            fh.seek(seen)
            chunk = fh.read()
    except OSError:
        return [], seen
    cut = chunk.rfind(b"\n") + 1
    return list(_CHUNK.finditer(chunk[:cut].decode(errors="replace"))), seen + cut


def _energy(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan
