"""What a run will cost before it runs: particles, steps and a wall-time forecast.

* Steps: every settle stage runs in chunks of ``chunk_steps`` until its gate closes, at most its
  cap (Experiment.stage_caps: the run's ``max_chunks``, a tap its own). How many chunks a stage
  takes is not known before it runs, nor how many taps a tap run makes before its curve levels
  off (Experiment.expected_stages); the
  prior is the median measured on the project's DEM test runs (PRIOR_FALLS), and once the case
  has HISTORY_MIN recorded runs of an experiment, the prior is scaled by the median ratio of
  their measured particle-steps (status.json) to what the prior said for them. The cap is
  printed beside it: the most a run can take.
* Seconds: particle-steps over this machine's measured particle-steps per second, plus the
  start-up time of one LIGGGHTS run. A particle-step is one of LIGGGHTS' atoms advanced one step:
  a clump (a rod of 2-3 spheres, effects/shape.py) counts its spheres, as the runs' own "Loop time
  ... atoms" lines do (status.json's particle_steps, every speed measured from them). Both come
  from a probe: a real fill deck of one sphere size (packcli/dem/probe/case.toml, ~1,400 spheres,
  cut after PROBE_CHUNKS chunks), run once per machine, binary and MPI size and cached
  (PACKCLI_CACHE_DIR, else $XDG_CACHE_HOME/packcli, else ~/.cache/packcli). A probe on a busy
  machine prices every later forecast slow: delete the cache file to measure again. The probe's
  one-size spheres run 1.3-3.8x (median 2.2x) faster per sphere than the paper case's beds, so
  once a case has recorded HISTORY_MIN runs of an experiment (of the sweep's model, else of any),
  their median speed replaces the probe's (speed_history); the start-up stays the probe's.
* A sweep's wall time: the runs packed onto ``jobs`` slots, largest first (LPT scheduling).

Measured forecast against measured wall time: benchmarks/forecast_check.py (fresh sweeps) and
benchmarks/forecast_hindcast.py (a case's recorded runs, each left out of its own history).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import re
import statistics
import tempfile
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from ..constants import GRAVITY
from ..errors import PackcliError
from ..fileio import CONFIG_CAP, dumps, read_regular, write_text
from .energy_budget import NO_BUDGET
from .profile import Profile
from .render import render
from .runner import run_in_folder
from .setup import build_setup

# How long a settle stage runs, in units of the pour's fall time sqrt(2 z_top / g) (z_top: the
# top of the insertion region): the medians over the project's DEM test runs on LIGGGHTS 3.8
# (514 finished runs of tests/data/dem_case, 2026-12-15; 10th-90th percentiles about -30 % /
# +60 %). In fall times rather than chunks because a chunk is sqrt(d_max / g) long: a bed of fine
# particles in a case's one apparatus takes more chunks to settle (measured on the paper case's
# S bed: 1.7x the chunks of its L-rich beds).
# a tap of 0.4 apparatus lengths settles in 1.3-1.4 fall times on the test case's beds
# (benchmarks/tap_strength.py; the 3 mm taps before took 2.1, 4-diameter strokes 3.0); the default
# stroke, half the finest D50, settles a tap in a third fewer chunks (paper case: medians 6-15 per
# tap against 9-19 at 0.4): the prior is kept, on the safe side; a case's own runs replace it
PRIOR_FALLS = {("fill", "fill"): 2.3, ("tap", "fill"): 2.1, ("tap", "tap"): 1.4, ("repose", "heap"): 5.5}
PRIOR_FALLBACK = 3.0
HISTORY_MIN = 3  # runs of a stage before the case's own history replaces the prior
PROBE_CHUNKS = 30
PROBE_CASE = Path(__file__).resolve().parent / "probe" / "case.toml"
PROBE_TIMEOUT_S = 120.0  # the probe takes ~2 s here; a binary that hangs must not hold a sweep


class ProbeFailed(PackcliError):
    """The probe run did not give a speed (no binary, a crash)."""


@dataclass
class Probe:
    particle_steps_per_s: float
    startup_s: float  # wall time of a run beyond its loop time (start, insertion, output)
    particles: int
    steps: int
    wall_time_s: float
    measured: str  # UTC date and time of the probe
    cache_file: str = ""
    cached: bool = False


@dataclass
class Forecast:
    run_id: str
    experiment: str
    mixture: str
    seed: int
    particles: int
    spheres: int  # LIGGGHTS' atoms: a clump counts its spheres (what a particle-step counts)
    dt: float
    chunk_steps: int
    stages: int
    steps: int  # expected
    steps_cap: int  # the time caps of every stage
    wall_s: float | None  # expected, None without a probe
    wall_cap_s: float | None
    basis: str  # where the expected chunks came from


def stage_kind(stage: str) -> str:
    """tap1, tap2 ... -> tap: the stages whose lengths are alike."""
    return re.sub(r"\d+$", "", stage)


def drop_time(geometry: dict) -> float:
    """Free fall from the top of the insertion region to the floor (s): the prior's unit of time
    (the experiments' Layout.fall_time is how long a pour takes, which for a funnel includes its
    discharge; meta.json keeps the geometry, so old runs can be priced too)."""
    return math.sqrt(2.0 * float(geometry["insert_z_hi_m"]) / GRAVITY)


def prior_steps(experiment: str, stages: list[str], chunk_steps: int, caps: list[int], dt: float,
                geometry: dict) -> int:
    """The steps of a run whose every stage takes its prior time (whole chunks, within its cap;
    ``caps`` per stage, in the order of ``stages``)."""
    chunks_per_fall = drop_time(geometry) / (chunk_steps * dt)
    return 1 + sum(min(max(1, math.ceil(PRIOR_FALLS.get((experiment, stage_kind(s)), PRIOR_FALLBACK)
                                        * chunks_per_fall)), cap) * chunk_steps for s, cap in zip(stages, caps))


def recorded_runs(case, skip: str | None = None):
    """(model folder, run folder name, status, meta) of every run the case has recorded that did
    real work (finished, or stopped at its time cap: a heap that never settles), but the runs named
    ``skip`` (a hindcast leaves the run it prices out). Unreadable or foreign files are skipped:
    history only informs a forecast."""
    root = Path(case.results_dir()) / "dem"
    if not root.is_dir():
        return
    inside = root.resolve()
    for status in sorted(root.glob("*/*/runs/*/status.json")):
        try:
            if status.is_symlink() or not status.parent.resolve().is_relative_to(inside):
                continue  # only the case's own run folders
            if status.parent.name == skip:
                continue
            st = json.loads(read_regular(status, CONFIG_CAP))
            if st.get("status") not in ("finished", "not_settled") or not st.get("particle_steps"):
                continue
            meta = json.loads(read_regular(status.parent / "meta.json", CONFIG_CAP))
        except (OSError, ValueError, PackcliError):
            continue
        if isinstance(st, dict) and isinstance(meta, dict):
            yield status.parents[3].name, status.parent.name, st, meta  # <model>/<resolution>/runs/<run>


def spheres_per_particle(classes: list) -> float:
    """The number mean of spheres per particle of a run's classes (meta.json's "classes": a
    clump counts its spheres, a sphere 1), number fractions from mass fractions (n ~ w / d^3, d
    the volume-equivalent diameter). A run of rods does this many times the particle-steps of its
    particles (the module text)."""
    n = [float(c["mass_fraction"]) / float(c["diameter_m"]) ** 3 for c in classes]
    return sum(ni * max(1, int(c.get("spheres", 1))) for ni, c in zip(n, classes)) / sum(n)


def work_history(case, skip: str | None = None) -> dict:
    """experiment -> the measured particle-steps of each recorded run of the case over
    what the prior forecast it (its estimated particles x their spheres x prior_steps). The ratio
    carries what the prior cannot know: how fast this case's beds settle and, for a heap, how many
    particles leave the plate (not how many spheres a particle is: a rod model's runs and a sphere
    model's price each other's)."""
    from .experiments import experiment as experiment_named
    from .run_folder import stage_caps

    out: dict = {}
    for _, _, st, meta in recorded_runs(case, skip):
        try:
            name = str(meta["experiment"])
            stages = experiment_named(name).expected_stages(meta["protocol"])
            spheres = int(meta["estimated_particles"]) * spheres_per_particle(meta["classes"])
            prior = spheres * prior_steps(name, stages, int(meta["chunk_steps"]), stage_caps(meta), float(meta["dt"]),
                                          meta["geometry"])
            ratio = float(st["particle_steps"]) / prior
        except (ValueError, KeyError, TypeError, ZeroDivisionError, PackcliError):
            continue
        if math.isfinite(ratio) and ratio > 0:
            out.setdefault(name, []).append(ratio)
    return out


def speed_history(case, model_folder: str, skip: str | None = None) -> dict:
    """experiment -> (the measured particle-steps per second of loop time of recorded runs, whose).
    The probe's one-size spheres run 1.3-3.8x faster per sphere than the paper case's beds (a
    wide PSD's neighbour lists, clumps of spheres: benchmarks/forecast_hindcast.py), so a case's own
    speeds replace it: the model's runs of the experiment once there are HISTORY_MIN (its deck's
    sizes, shapes and contact model), else the case's runs of it (each run once: a deck another
    model took is one run), else none."""
    own: dict = {}
    case_runs: dict = {}
    for model, run, st, meta in recorded_runs(case, skip):
        try:
            rate = float(st["particle_steps"]) / float(st["loop_time_s"])
            name = str(meta["experiment"])
        except (KeyError, TypeError, ValueError, ZeroDivisionError):
            continue
        if not (math.isfinite(rate) and rate > 0):
            continue
        case_runs.setdefault(name, {})[run] = rate
        if model == model_folder:
            own.setdefault(name, []).append(rate)
    out = {}
    for name, rates in case_runs.items():
        if len(own.get(name, ())) >= HISTORY_MIN:
            out[name] = (own[name], "of the model")
        elif len(rates) >= HISTORY_MIN:
            out[name] = (list(rates.values()), "of the case")
    return out


def forecast(rendered, history: dict, probe: Probe | None, speeds: dict | None = None) -> Forecast:
    """The run's expected steps (its prior, scaled by the case's recorded runs of the same
    experiment once there are HISTORY_MIN of them) and wall time, and the caps. The seconds come
    at the median speed of ``speeds`` (speed_history) where it has the experiment, else at the
    probe's; the start-up time is the probe's."""
    from .experiments import experiment as experiment_named

    setup = rendered.setup
    exp = experiment_named(setup.experiment)
    stages = exp.stages(setup.protocol)
    steps = prior_steps(setup.experiment, exp.expected_stages(setup.protocol), setup.chunk_steps, setup.stage_caps,
                        setup.dt, setup.geometry)
    steps_cap = 1 + sum(setup.stage_caps) * setup.chunk_steps
    seen = history.get(setup.experiment, [])
    basis = "prior"
    if len(seen) >= HISTORY_MIN:
        k = statistics.median(seen)
        steps = min(steps * k, steps_cap)
        basis = f"x{k:.2f}, {len(seen)} runs of the case"
    n_particles = int(setup.estimated_particles)
    n_spheres = int(round(n_particles * spheres_per_particle(rendered.meta["classes"])))
    wall = wall_cap = None
    if probe is not None:
        rate = probe.particle_steps_per_s
        if (speeds or {}).get(setup.experiment):
            rates, whose = speeds[setup.experiment]
            rate = statistics.median(rates)
            basis += f"; {rate:.3g}/s, {len(rates)} runs {whose}"
        wall = probe.startup_s + n_spheres * steps / rate
        wall_cap = probe.startup_s + n_spheres * steps_cap / rate
    return Forecast(rendered.run_id, setup.experiment, setup.mixture, setup.seed, n_particles, n_spheres, setup.dt,
                    setup.chunk_steps, len(stages), int(round(steps)), int(steps_cap), wall, wall_cap, basis)


def makespan(seconds: list[float], jobs: int) -> float:
    """The wall time of runs packed largest first onto ``jobs`` slots (LPT: within 4/3 of optimal)."""
    slots = [0.0] * max(1, int(jobs))
    for s in sorted(seconds, reverse=True):
        i = slots.index(min(slots))
        slots[i] += s
    return max(slots) if seconds else 0.0


def cache_dir() -> Path:
    if os.environ.get("PACKCLI_CACHE_DIR"):
        return Path(os.environ["PACKCLI_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "packcli"


def _cpu_model() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text(errors="replace")
    except OSError:
        return platform.processor()
    m = re.search(r"^model name\s*:\s*(.+)$", text, re.M)
    return m.group(1).strip() if m else platform.processor()


def probe_key(profile: Profile, version: str) -> str:
    """What the probe's speed depends on: the machine, the binary, its version and the MPI size."""
    binary = Path(profile.binary()).resolve()
    st = binary.stat()
    parts = [platform.node(), _cpu_model(), str(binary), str(st.st_size), str(int(st.st_mtime)), version,
             str(profile.mpi), PROBE_CASE.read_text()]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def probe(profile: Profile | None = None, *, refresh: bool = False) -> Probe:
    """This machine's particle-steps per second: cached, else measured by one short real run."""
    profile = profile or Profile.from_env()
    try:
        version = profile.version()
        key = probe_key(profile, version)
    except (PackcliError, OSError) as exc:
        raise ProbeFailed(f"no speed probe: {exc}") from None
    path = cache_dir() / f"probe-{key}.json"
    if not refresh and path.is_file() and not path.is_symlink():
        try:
            data = json.loads(read_regular(path, CONFIG_CAP))
            p = Probe(**{k: data[k] for k in ("particle_steps_per_s", "startup_s", "particles", "steps",
                                              "wall_time_s", "measured")})
            if math.isfinite(p.particle_steps_per_s) and p.particle_steps_per_s > 0 and p.startup_s >= 0:
                return replace(p, cache_file=str(path), cached=True)
        except (OSError, ValueError, KeyError, TypeError, PackcliError):
            pass  # a garbled cache is measured again
    p = measure_probe(profile, version)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_text(path, dumps({**asdict(p), "cache_file": "", "cached": False}))
        p.cache_file = str(path)
    except OSError:
        pass  # an unwritable cache only means the next forecast probes again
    return p


def measure_probe(profile: Profile, version: str) -> Probe:
    from ..case.loader import load_case

    case = load_case(PROBE_CASE)
    setup = build_setup(case, "1", "fill", resolution="quick")
    setup = replace(setup, max_chunks=PROBE_CHUNKS, stage_caps=[PROBE_CHUNKS])
    rendered = render(setup, version, model_name="probe")
    with tempfile.TemporaryDirectory(prefix="packcli-probe-") as tmp:
        folder = Path(tmp)
        for name, content in rendered.files.items():
            (folder / name).write_bytes(content)
        st = run_in_folder(folder, rendered.run_id, profile=profile, timeout_s=PROBE_TIMEOUT_S,
                           budget=NO_BUDGET)
    if st.failure or st.loop_time_s <= 0 or st.particle_steps <= 0:
        raise ProbeFailed(f"the speed probe did not run: {st.failure or 'no loop time'} {st.message}".strip())
    return Probe(st.particle_steps / st.loop_time_s, max(0.0, st.wall_time_s - st.loop_time_s),
                 int(setup.estimated_particles), st.steps, st.wall_time_s,
                 time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
