"""A sweep: render every (experiment, mixture, replicate) of a case, run them (cached, in
parallel), collect the observables and write the tidy tables ``packcli compare --model dem``
reads. Layout under the case::

    results/dem/<model>/<resolution>/
        runs/<run_id>/           one folder per run (deck, meta, log, dumps, status.json, result.json)
        manifest.json            the runs of this sweep, with their status
        runs.csv                 one row per run
        results.csv              one row per (mixture, observable): mean over finished replicates, sem
"""

from __future__ import annotations

import fcntl
import math
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .. import __version__
from ..case.dem_table import RESOLUTIONS
from ..case.validate import slug
from ..errors import InputError, PackcliError
from ..fileio import dumps, write_text
from . import RUN_TIMEOUT_S
from .cost import ProbeFailed, forecast, makespan, probe, speed_history, work_history
from .experiments import EXPERIMENTS, experiment, read_results
from .profile import Profile
from .render import render
from .runner import adoptable, adopt_finished, execute, load_status, reused_status
from .setup import build_setup


@dataclass
class SweepResult:
    folder: Path
    runs: list  # RunStatus
    results: pd.DataFrame
    planned: list = field(default_factory=list)

    forecasts: dict = field(default_factory=dict)  # run_id -> Forecast (empty without a probe)
    forecast_wall_s: float | None = None
    wall_time_s: float = 0.0

    @property
    def failed(self):
        return [r for r in self.runs if not r.ok]

    def own_results(self) -> pd.DataFrame:
        """The results at the points this sweep ran: ``results`` is its folder's table, which
        also keeps the rows of earlier sweeps of the model (other mixtures; other experiments,
        such as another seed's heaps where this sweep ran the beds)."""
        ran = {(r.meta["experiment"], r.meta["mixture"]) for r in self.planned}
        return self.results[[(e, m) in ran for e, m in zip(self.results.experiment, self.results.mixture)]]


@dataclass
class DryRun:
    """What a sweep would run and cost, before it runs (nothing is written to the case)."""

    folder: Path
    forecasts: list  # Forecast, one per run of the plan
    convergence: str | None  # convergence_summary of the plan
    cached: set  # run_ids already done (a sweep would not run them again)
    probe: object  # cost.Probe, or None when LIGGGHTS could not be probed
    probe_error: str
    jobs: int
    timed_out: set = field(default_factory=set)  # of cached: killed by a limit no longer than this one
    size_spread: str | None = None  # size_spread_summary of the plan
    # run_id -> the other model whose finished run of the same deck the sweep would take
    adopted: dict = field(default_factory=dict)
    models: dict = field(default_factory=dict)  # run_id -> its model, in a queue of several (dry_run_queue)

    @property
    def to_run(self):
        return [f for f in self.forecasts if f.run_id not in self.cached and f.run_id not in self.adopted]

    @property
    def particle_steps(self) -> float:
        """Expected particle-steps of the runs still to run (a clump's spheres each count)."""
        return float(sum(f.spheres * f.steps for f in self.to_run))

    @property
    def wall_s(self) -> float | None:
        if self.probe is None:
            return None
        return makespan([f.wall_s for f in self.to_run], self.jobs)

    @property
    def wall_cap_s(self) -> float | None:
        if self.probe is None:
            return None
        return makespan([f.wall_cap_s for f in self.to_run], self.jobs)


def sweep_dir(case, model: str, resolution: str) -> Path:
    return case.results_dir() / "dem" / slug(model) / resolution


@dataclass(frozen=True)
class SeedsPerPoint:
    """Seeds per point where one number for every point would waste runs or leave a cheap, noisy
    point with one draw (the paper case's quick L heap: 576 spheres poured, whose angle scatters
    by ~7 deg SD over seeds and sometimes gives no heap, at seconds a run against the S heap's
    ~40 min). ``at``: (experiment, mixture, seeds) triples; every other point has ``default``
    (None: the resolution's)."""

    default: int | None = None
    at: tuple = ()

    def seeds(self, experiment: str, mixture: str, resolution: str) -> int:
        for e, m, n in self.at:
            if (e, m) == (experiment, mixture):
                return int(n)
        return self.default or RESOLUTIONS[resolution].replicates


def seeds_at(replicates, experiment: str, mixture: str, resolution: str) -> int:
    """A point's seeds: ``replicates`` is a count, None (the resolution's) or a SeedsPerPoint."""
    if isinstance(replicates, SeedsPerPoint):
        return replicates.seeds(experiment, mixture, resolution)
    return replicates or RESOLUTIONS[resolution].replicates


def check_seeds_per_point(case, replicates):
    """Every point a SeedsPerPoint names is an experiment and a mixture of the case, once."""
    if not isinstance(replicates, SeedsPerPoint):
        return
    points = [(e, m) for e, m, _ in replicates.at]
    for i, (e, m) in enumerate(points):
        if (e, m) in points[:i]:
            raise InputError(f"{e}/{m} is given twice", field="--replicates-at")
        experiment(e, field="--replicates-at")
        if m not in case.mixtures:
            raise InputError(f"{m!r} is not a mixture of the case ({', '.join(case.mixtures)})",
                             field="--replicates-at")


def plan(case, experiments, mixtures=None, *, resolution="default", replicates=None, mpi=1, settings=None,
         model="baseline", version="unknown", seed_offset=0):
    """Render every run of the sweep (cheap, and it validates everything before anything runs)."""
    for opt, names in (("--experiments", experiments), ("--mixtures", mixtures)):
        if names is not None and (not names or len(set(names)) != len(names)):
            raise InputError("must name each item once, and at least one", field=opt)
    for e in experiments:
        experiment(e, field="--experiments")
    if resolution not in RESOLUTIONS:
        raise InputError(f"must be one of {', '.join(RESOLUTIONS)}", field="--resolution")
    for m in mixtures or []:
        if m not in case.mixtures:
            raise InputError(f"{m!r} is not a mixture of the case ({', '.join(case.mixtures)})", field="--mixtures")
    check_seeds_per_point(case, replicates)
    out = []
    for e in experiments:
        for mix in (mixtures or EXPERIMENTS[e].default_mixtures(case)):
            reps = seeds_at(replicates, e, mix, resolution)
            for seed in range(1 + seed_offset, reps + 1 + seed_offset):
                setup = build_setup(case, mix, e, resolution=resolution, seed=seed, settings=settings, mpi=mpi)
                out.append(render(setup, version, model_name=model))
    return out


def convergence_summary(rendered) -> str | None:
    """One line on the runs of a plan that are not converged (their meta.json says why), or None."""
    beds = [r.meta["convergence"] for r in rendered if r.meta.get("convergence")]
    bad = [c for c in beds if not c["converged"]]
    if not bad:
        return None
    narrow = sum(not c["width_converged"] for c in bad)
    worst = max(c["class_shortfall"] for c in bad)
    parts = [f"{narrow} in a cell narrower than converged"] if narrow else []
    if worst > 0:
        parts.append(f"size classes leave up to {100 * worst:.1f} points of packing out")
    return (f"not converged: {len(bad)} of {len(beds)} bed runs ({'; '.join(parts)}; benchmarks/convergence.py, "
            "each run's meta.json)")


# past this size spread (largest sphere over smallest) no forecast was checked: the coarse-rod beds
# (6.8) ran 1.1-1.5x theirs beside other runs (README, step 3d), psd_width's nine beds (10.3) in 90
# min on an earlier machine against today's 3.0-h forecast; the full-PSD 4:4 bed (25.9) spent 92 % of its time building neighbour lists, which
# the equal-sphere probe never sees, while its 1:7 bed (25.9, few fines) met its forecast (docs/dem.md)
FORECAST_CHECKED_SPREAD = 12.0


def size_spread_summary(rendered) -> str | None:
    """One line on the runs of a plan whose sizes lie further apart than any forecast was checked
    on, or None."""
    spreads = [max(c["diameter_m"] for c in r.meta["classes"]) / min(2.0 * c["atom_radius_m"] for c in r.meta["classes"])
               for r in rendered]
    wide = [x for x in spreads if x > FORECAST_CHECKED_SPREAD]
    if not wide:
        return None
    return (f"forecast unchecked: {len(wide)} run(s) with spheres up to {max(wide):.3g}x apart in size (checked up to "
            f"{FORECAST_CHECKED_SPREAD:.0f}x): LIGGGHTS' neighbour lists can make such a run many times slower than "
            "forecast (docs/dem.md, Neighbour lists)")


# a tapped bed with more of its interior crystal-like than this has ordered (a random packing has
# ~0; the test case's one-size beds 0-35 % after 60 taps, 35-100 % after 500: docs/dem.md)
ORDERED_SHARE = 0.1


def order_summary(runs) -> str | None:
    """One line on the finished tap runs whose bed has crystallised, or None."""
    shares = [r.result.get("crystalline") for r in runs if r.ok and r.result]
    ordered = [x for x in shares if x is not None and x == x and x > ORDERED_SHARE]
    if not ordered:
        return None
    return (f"ordered: {len(ordered)} tapped bed(s) over {100 * ORDERED_SHARE:.0f} % crystal-like (up to "
            f"{100 * max(ordered):.0f} %): beds of one size crystallise as they are tapped, which a powder with a "
            "spread of sizes cannot (runs.csv column crystalline; docs/dem.md, The tap)")


def is_done(runs_dir: Path, run_id: str, timeout_s: float) -> bool:
    """A run a sweep with this wall-clock limit would take from its folder instead of running it
    (runner.reused_status)."""
    return reused_status(load_status(Path(runs_dir) / run_id), timeout_s)


def price(case, rendered, profile: Profile, folder: Path):
    """(forecast per run_id, the probe or None, why not): a probe that cannot run leaves the
    particles and steps known and the seconds unknown. ``folder``: the sweep's (sweep_dir), whose
    model's recorded speeds price its runs."""
    try:
        p, why = probe(profile), ""
    except ProbeFailed as exc:
        p, why = None, str(exc)
    history, speeds = work_history(case), speed_history(case, folder.parent.name)
    return {r.run_id: forecast(r, history, p, speeds) for r in rendered}, p, why


def dry_run(case, experiments, mixtures=None, *, resolution="default", replicates=None, jobs=1, mpi=1, settings=None,
            model="baseline", force=False, seed_offset=0, timeout_s=RUN_TIMEOUT_S) -> DryRun:
    """Plan a sweep and price it: every run's particles, steps and forecast wall time."""
    profile = Profile.from_env(mpi)
    try:
        version = profile.version()
    except Exception:  # binary missing: the plan is still rendered and counted
        version = "unknown"
    rendered = plan(case, experiments, mixtures, resolution=resolution, replicates=replicates, mpi=mpi,
                    settings=settings, model=model, version=version, seed_offset=seed_offset)
    folder = sweep_dir(case, model, resolution)
    prices, p, why = price(case, rendered, profile, folder)
    done = set() if force else {r.run_id for r in rendered if is_done(folder / "runs", r.run_id, timeout_s)}
    timed_out = {i for i in done if load_status(folder / "runs" / i).failure == "timeout"}
    adopted = {}
    if not force:  # as the sweep does (_run_locked): the same deck finished under another model
        others = other_models_runs(case, resolution, folder / "runs")
        for r in rendered:
            if r.run_id not in done and (src := adoptable(r, folder / "runs", others)) is not None:
                adopted[r.run_id] = src.parent.parent.parent.name  # <model>/<resolution>/runs/<run_id>
    return DryRun(folder, [prices[r.run_id] for r in rendered], convergence_summary(rendered), done, p, why,
                  int(jobs), timed_out, size_spread_summary(rendered), adopted)


def dry_run_queue(case, requests, *, resolution="default", replicates=None, jobs=1, timeout_s=RUN_TIMEOUT_S,
                  seed_offset=0) -> DryRun:
    """Price a queue of several models' sweeps (run_queue's ``requests``) before it runs: each
    model's runs as its own dry run prices them (its recorded speeds, its cached and adopted runs),
    a deck two requests share once (the queue runs it once), all on one pool of ``jobs``. At least
    one request (the first's probe is the queue's)."""
    parts = [(model, dry_run(case, experiments, mixtures, resolution=resolution, replicates=replicates, jobs=jobs,
                             settings=settings, model=model, seed_offset=seed_offset, timeout_s=timeout_s))
             for settings, model, experiments, mixtures in requests]
    first = parts[0][1]
    out = DryRun(case.results_dir() / "dem", [], None, set(), first.probe, first.probe_error, int(jobs))
    notes = {"convergence": [], "size_spread": []}
    for model, part in parts:
        for f in part.forecasts:
            if f.run_id in out.models:
                continue  # the same deck in an earlier request: one run
            out.forecasts.append(f)
            out.models[f.run_id] = model
        out.cached |= part.cached
        out.timed_out |= part.timed_out
        out.adopted.update({k: v for k, v in part.adopted.items() if k not in out.adopted})
        for key in notes:
            if getattr(part, key) and getattr(part, key) not in notes[key]:
                notes[key].append(getattr(part, key))
    out.convergence = "\n".join(notes["convergence"]) or None
    out.size_spread = "\n".join(notes["size_spread"]) or None
    return out


def run_sweep(case, experiments=("tap",), mixtures=None, *, resolution="default", replicates=None, jobs=1, mpi=1,
              force=False, timeout_s=RUN_TIMEOUT_S, settings=None, model="baseline", on_event=None,
              executor: str = "local", scheduler: str | None = None, seed_offset: int = 0) -> SweepResult:
    profile = Profile.from_env(mpi)
    try:
        version = profile.version()
    except Exception:  # binary missing: every run will record it as its failure
        version = "unknown"
    rendered = plan(case, experiments, mixtures, resolution=resolution, replicates=replicates, mpi=mpi,
                    settings=settings, model=model, version=version, seed_offset=seed_offset)
    folder = sweep_dir(case, model, resolution)
    runs_dir = folder / "runs"
    if executor not in ("local", "dask"):
        raise InputError(f"must be local or dask (got {executor!r})", field="--executor")
    make_folder(runs_dir)
    with sweep_lock(folder):
        check_tables(folder)
        prices, _, _ = price(case, rendered, profile, folder)
        return _run_locked(case, rendered, folder, runs_dir, profile, version, experiments, resolution, model,
                           jobs, force, timeout_s, on_event, executor, scheduler, prices)


def make_folder(path: Path):
    """mkdir -p, with a file in the way reported as one line."""
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        path = Path(path)
        blocker = next((p for p in (path, *path.parents) if p.exists() and not p.is_dir()), path)
        raise InputError("is a file where packcli keeps a folder: move it away", file=str(blocker)) from None
    except OSError as exc:
        raise InputError(f"cannot be created ({exc.strerror})", file=str(path)) from None


class SweepBusy(PackcliError):
    """Another sweep holds the lock of this sweep folder."""


@contextmanager
def sweep_lock(folder: Path):
    """One sweep per folder at a time: a second one refuses at once (the tables and manifest
    are written by one process only). The lock is an flock, released by the kernel even when
    the holder is killed with SIGKILL."""
    path = Path(folder) / ".lock"
    try:
        fh = open(path, "a+")
    except OSError as exc:
        raise InputError(f"the sweep's lock file cannot be opened ({exc.strerror}): remove it", file=str(path)) from None
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        who = fh.read().strip() or "another process"
        fh.close()
        raise SweepBusy(f"{folder}: another sweep is running on this folder ({who}); wait for it or stop it") from None
    try:
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()}\n")
        fh.flush()
        yield
    finally:
        fcntl.flock(fh, fcntl.LOCK_UN)
        fh.close()


def _dask_task(rendered, runs_dir, timeout_s, force, mpi):
    """One run on a dask worker: the worker runs LIGGGHTS in the run folder (shared file system)
    and returns the run's status."""
    return execute(rendered, Path(runs_dir), profile=Profile.from_env(mpi), timeout_s=timeout_s, force=force,
                   read_results=read_results)


def _run_dask(rendered, runs_dir, timeout_s, force, mpi, scheduler, jobs, statuses, on_event):
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise InputError("needs dask.distributed: pip install 'packcli[dask]'", field="--executor") from None
    cluster = None
    if scheduler:
        client = Client(scheduler, timeout="30s")
    else:  # no scheduler given: a local cluster of `jobs` single-threaded workers
        cluster = LocalCluster(n_workers=max(1, int(jobs)), threads_per_worker=1, processes=True,
                               dashboard_address=None)
        client = Client(cluster)
    futs = {}
    try:
        for r in rendered:
            futs[client.submit(_dask_task, r, str(runs_dir), timeout_s, force, mpi, key=f"packcli-{r.run_id}",
                               pure=False)] = r
        for fut in dask_completed(list(futs)):
            r = futs[fut]
            statuses[r.run_id] = fut.result()
            if on_event:
                on_event(r, statuses[r.run_id], len(statuses), len(rendered))
    except BaseException:
        client.cancel(list(futs))
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def other_models_runs(case, resolution: str, runs_dir) -> list[Path]:
    """The run folders of the case's other models at this resolution (real folders inside the
    case's results only: a symlinked model folder is not followed)."""
    dem = (case.results_dir() / "dem").resolve()
    own = Path(runs_dir).resolve()
    return [d for d in sorted(dem.glob(f"*/{resolution}/runs"))
            if d.resolve().parent.parent.parent == dem and d.resolve() != own]


def _run_locked(case, rendered, folder, runs_dir, profile, version, experiments, resolution, model, jobs, force,
                timeout_s, on_event, executor="local", scheduler=None, prices=None):
    prices = prices or {}
    if not force:  # the same deck finished under another model of this resolution is that run
        others = other_models_runs(case, resolution, runs_dir)
        for r in rendered:
            if not is_done(runs_dir, r.run_id, timeout_s):
                adopt_finished(r, runs_dir, others)
    todo = [r for r in rendered if force or not is_done(runs_dir, r.run_id, timeout_s)]
    forecast_wall = (makespan([prices[r.run_id].wall_s for r in todo], jobs)
                     if all(prices.get(r.run_id) and prices[r.run_id].wall_s is not None for r in todo) else None)
    statuses = {}
    cancel = threading.Event()
    t0 = time.monotonic()
    if executor == "dask":
        _run_dask(largest_first(rendered, prices), runs_dir, timeout_s, force, profile.mpi, scheduler, jobs, statuses,
                  on_event)
        return _write_tables(case, rendered, statuses, folder, version, experiments, resolution, model, t0, prices,
                             forecast_wall)

    order = largest_first(rendered, prices)
    done = _execute_pool([(r, runs_dir) for r in order], jobs, profile, timeout_s, force, cancel, on_event)
    statuses.update({r.run_id: st for r, st in zip(order, done)})
    return _write_tables(case, rendered, statuses, folder, version, experiments, resolution, model, t0, prices,
                         forecast_wall)


def _execute_pool(items, jobs, profile, timeout_s, force, cancel, on_event=None) -> list:
    """Run (rendered, runs_dir) items, started in this order on ``jobs`` threads (each LIGGGHTS
    its own process); their statuses in the items' order. Ctrl-C / SIGTERM stops every LIGGGHTS
    of the pool (finished runs are already in place)."""
    def one(item):
        r, runs_dir = item
        return execute(r, runs_dir, profile=profile, timeout_s=timeout_s, force=force, read_results=read_results,
                       cancel=cancel)

    out = [None] * len(items)
    pool = ThreadPoolExecutor(max_workers=max(1, int(jobs)))
    try:
        futs = {pool.submit(one, item): i for i, item in enumerate(items)}
        for n, fut in enumerate(as_completed(futs), 1):
            i = futs[fut]
            out[i] = fut.result()
            if on_event:
                on_event(items[i][0], out[i], n, len(items))
    except BaseException:
        cancel.set()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return out


@dataclass
class QueueResult:
    """Several sweeps run as one queue: each sweep's result, and how busy the cores were."""

    sweeps: list  # SweepResult, one per request
    jobs: int
    wall_time_s: float
    busy_s: float  # wall seconds of the runs that ran (not cached, not adopted)
    ran: int

    @property
    def utilisation(self) -> float | None:
        """Busy core-seconds over the cores' seconds while the queue ran (None: nothing ran)."""
        return self.busy_s / (self.jobs * self.wall_time_s) if self.ran and self.wall_time_s > 0 else None


def run_queue(case, requests, *, resolution="default", replicates=None, jobs=1, timeout_s=RUN_TIMEOUT_S,
              on_event=None, seed_offset=0) -> QueueResult:
    """Sweeps of several models as one queue (issue #14: a diagnosis ran each candidate's sweep
    after the last, each waiting for its slowest run while a core stood idle). ``requests``:
    (settings, model, experiments, mixtures) tuples. Every run of every request is rendered and
    priced first, then all of them run in one pool of ``jobs``, the dearest first; a deck two
    requests share runs once and the other model's folder adopts it. Each model's folder gets its
    tables as a sweep of its own would write them. ``seed_offset``: every request's seeds (synth's truths)."""
    from contextlib import ExitStack

    profile = Profile.from_env(1)
    try:
        version = profile.version()
    except Exception:  # binary missing: every run will record it as its failure
        version = "unknown"
    sweeps = []
    for settings, model, experiments, mixtures in requests:
        rendered = plan(case, experiments, mixtures, resolution=resolution, replicates=replicates, settings=settings,
                        model=model, version=version, seed_offset=seed_offset)
        folder = sweep_dir(case, model, resolution)
        make_folder(folder / "runs")
        sweeps.append((model, tuple(experiments), rendered, folder))
    t0 = time.monotonic()
    with ExitStack() as stack:
        for folder in sorted({s[3] for s in sweeps}):  # one order for every queue: no two wait on each other
            stack.enter_context(sweep_lock(folder))
            check_tables(folder)
        first, items = {}, []
        for _, _, rendered, folder in sweeps:
            runs_dir = folder / "runs"
            others = other_models_runs(case, resolution, runs_dir)
            for r in rendered:
                if not is_done(runs_dir, r.run_id, timeout_s):
                    adopt_finished(r, runs_dir, others)
                if r.run_id not in first and not is_done(runs_dir, r.run_id, timeout_s):
                    first[r.run_id] = runs_dir
                    items.append((r, runs_dir))
        prices = {}
        for runs_dir in {d for _, d in items}:  # each at its own model's speeds
            prices.update(price(case, [r for r, d in items if d == runs_dir], profile, runs_dir.parent)[0])
        order = {id(r): i for i, r in enumerate(largest_first([r for r, _ in items], prices))}
        items.sort(key=lambda it: order[id(it[0])])
        ran = _execute_pool(items, jobs, profile, timeout_s, False, threading.Event(), on_event)
        busy = sum(st.wall_time_s for st in ran if not st.cached)
        outcome = {r.run_id: st for (r, _), st in zip(items, ran)}
        results = []
        for model, experiments, rendered, folder in sweeps:
            runs_dir = folder / "runs"
            statuses = {}
            for r in rendered:
                if not is_done(runs_dir, r.run_id, timeout_s) and first.get(r.run_id) not in (None, runs_dir):
                    adopt_finished(r, runs_dir, [first[r.run_id]])  # a deck another request ran
                if is_done(runs_dir, r.run_id, timeout_s):
                    statuses[r.run_id] = execute(r, runs_dir, profile=profile, timeout_s=timeout_s,
                                                 read_results=read_results)  # cached
                else:  # ran and failed in a way a sweep retries: its status, not a second run now
                    statuses[r.run_id] = outcome[r.run_id]
            results.append(_write_tables(case, rendered, statuses, folder, version, experiments, resolution, model,
                                         t0, {}, None))
    return QueueResult(results, int(jobs), time.monotonic() - t0, busy, len(ran))


def largest_first(rendered, prices: dict) -> list:
    """The runs in the order a pool should start them: the dearest forecast first, so that no
    long run starts last while the other slots stand idle (what the makespan forecast assumes)."""
    def cost(r):
        fc = prices.get(r.run_id)
        if fc is None:
            return r.setup.estimated_particles
        return fc.wall_s if fc.wall_s is not None else fc.spheres * fc.steps
    return sorted(rendered, key=cost, reverse=True)


def _write_tables(case, rendered, statuses, folder, version, experiments, resolution, model, t0, prices,
                  forecast_wall):
    runs = [statuses[r.run_id] for r in rendered]
    table = merge_runs(folder / "runs.csv", runs_table(rendered, runs, prices))
    results = aggregate(table)
    write_text(folder / "runs.csv", table.to_csv(index=False, float_format="%.6g"))
    write_text(folder / "results.csv", results.to_csv(index=False, float_format="%.6g"))
    wall = time.monotonic() - t0
    manifest = {"case": case.id, "model": model, "resolution": resolution, "packcli_version": __version__,
                "liggghts_version": version, "experiments": list(experiments), "wall_time_s": wall,
                "forecast_wall_s": forecast_wall,
                "runs": [{"run_id": r.run_id, "experiment": r.meta["experiment"], "mixture": r.meta["mixture"],
                          "seed": r.meta["seed"], "status": s.status, "failure": s.failure, "cached": s.cached,
                          "folder": str(Path("runs") / r.run_id), **_cost_fields(prices.get(r.run_id), s)}
                         for r, s in zip(rendered, runs)]}
    write_text(folder / "manifest.json", dumps(manifest))
    return SweepResult(folder, runs, results, rendered, prices, forecast_wall, wall)


def _cost_fields(fc, st) -> dict:
    """Forecast and measured side by side (a cached run's measurement is from when it ran)."""
    return {"particles_forecast": fc.particles if fc else None, "steps_forecast": fc.steps if fc else None,
            "steps_cap": fc.steps_cap if fc else None, "wall_time_forecast_s": fc.wall_s if fc else None,
            "steps": st.steps, "particle_steps": st.particle_steps, "wall_time_s": st.wall_time_s}


# the columns of a sweep folder's tables that packcli reads back
WITHIN_SUFFIX = "_within_se"  # runs.csv: a result's own standard error (Experiment.within_run_se)
TABLE_COLUMNS = {"runs.csv": ("experiment", "mixture"),
                 "results.csv": ("mixture", "experiment", "observable", "value", "sem", "n", "n_failed")}
TABLE_CAP = 256 << 20  # a runs table of 100,000 runs is about 30 MB


def check_tables(folder: Path):
    """The tables a sweep will update must be readable before it runs (one InputError if not)."""
    for name in TABLE_COLUMNS:
        if (folder / name).exists() or (folder / name).is_symlink():
            read_table(folder / name)


def read_table(path: Path) -> pd.DataFrame:
    """A sweep folder's runs.csv or results.csv. Mixture labels stay strings ("08" is not 8);
    a table that is not one of packcli's (garbled, truncated, a directory) is one InputError."""
    import io

    from ..fileio import read_regular

    path = Path(path)
    raw = read_regular(path, TABLE_CAP)
    try:
        df = pd.read_csv(io.BytesIO(raw), dtype={"mixture": str, "run_id": str, "experiment": str,
                                                 "observable": str, "status": str, "failure": str})
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"is not a packcli {path.name} ({str(exc).splitlines()[0][:80]}): move it away and "
                         "sweep again to rebuild it", file=str(path)) from None
    missing = [c for c in TABLE_COLUMNS.get(path.name, ()) if c not in df.columns]
    if missing:
        raise InputError(f"is not a packcli {path.name} (no column {missing[0]!r}): move it away and sweep again "
                         "to rebuild it", file=str(path))
    return df


def merge_runs(path: Path, table: pd.DataFrame) -> pd.DataFrame:
    """A sweep of some mixtures updates the folder's tables: its (experiment, mixture) rows
    replace the old ones, the rest are kept (a later sweep of one mixture does not erase the others)."""
    if not path.exists():
        return table
    prev = read_table(path)
    done = set(zip(table.experiment, table.mixture.astype(str)))
    keep = [(e, m) not in done for e, m in zip(prev.experiment, prev.mixture.astype(str))]
    return pd.concat([prev[keep], table], ignore_index=True) if any(keep) else table


def runs_table(rendered, runs, prices=None) -> pd.DataFrame:
    rows = []
    for r, s in zip(rendered, runs):
        fc = (prices or {}).get(r.run_id)
        row = {"run_id": r.run_id, "experiment": r.meta["experiment"], "mixture": r.meta["mixture"],
               "seed": r.meta["seed"], "status": s.status, "failure": s.failure or "", "message": s.message,
               "wall_time_s": s.wall_time_s,
               "wall_time_forecast_s": fc.wall_s if fc and fc.wall_s is not None else math.nan,
               "steps": s.steps, "steps_forecast": fc.steps if fc else math.nan, "cached": s.cached,
               "whitelist_warning": bool(s.whitelist_warnings)}
        for k in ("bulk_pf", "tap_pf", "tap_pf_last", "tap_pf_se", "bulk_core_pf", "tap_core_pf", "repose_deg",
                  "hausner_ratio", "carr_index", "taps", "plateau_reached", "segregation", "bulk_segregation",
                  "levelling_points", "particles", "passed_fraction", "flow_coefficient", "discharge_s", "crystalline"):
            v = s.result.get(k) if s.result else None
            row[k] = float(v) if v is not None else math.nan
        # each result's own error, where its experiment knows one (a column <result>_within_se)
        own = EXPERIMENTS[r.meta["experiment"]].within_run_se(s.result) if s.ok and s.result else {}
        for k, v in own.items():
            if v is not None and math.isfinite(v) and k in EXPERIMENTS[r.meta["experiment"]].result_columns:
                row[k + WITHIN_SUFFIX] = float(v)
        rows.append(row)
    return pd.DataFrame(rows)


def aggregate(table: pd.DataFrame) -> pd.DataFrame:
    """Mean and standard error over the finished replicates (``sem``), and the error the runs carry
    by themselves (``within_sem``: their within-run SEs, Experiment.within_run_se, for the mean of
    n runs: sqrt(mean s_i^2 / n)); failed runs give no numbers."""
    rows = []
    if table.empty:
        return pd.DataFrame(columns=["mixture", "experiment", "observable", "value", "sem", "n", "n_failed",
                                     "within_sem"])
    for (mix, exp), g in table.groupby(["mixture", "experiment"], sort=False):
        ok = g[g.status == "finished"]
        for col in EXPERIMENTS[exp].result_columns:
            has = ok[col].notna()
            vals = ok.loc[has, col].to_numpy()
            own = ok.loc[has, col + WITHIN_SUFFIX].dropna().to_numpy() if col + WITHIN_SUFFIX in ok else []
            rows.append({"mixture": mix, "experiment": exp, "observable": col,
                         "value": float(vals.mean()) if len(vals) else math.nan,
                         "sem": float(vals.std(ddof=1) / math.sqrt(len(vals))) if len(vals) > 1 else math.nan,
                         "n": int(len(vals)), "n_failed": int(len(g) - len(ok)),
                         "within_sem": float(math.sqrt(np.mean(own**2) / len(vals))) if len(own) else math.nan})
    return pd.DataFrame(rows)


def prediction_sem(sem: float, within_sem: float) -> float:
    """A DEM prediction's standard error: the replicates' scatter and the runs' own errors in
    quadrature (0 where neither is known). With several replicates this counts the within-run part
    twice (it is in their scatter too): erring wide, where one replicate alone would count none."""
    parts = [x for x in (sem, within_sem) if x is not None and x == x]
    return float(math.hypot(*parts)) if parts else 0.0
