"""The loop's one way to ask the DEM: a model's settings and a plan (experiment -> mixtures) in,
predictions out — ``(mixture, observable) -> (mean, standard error over replicates)`` — from
real sweeps (cached like every run). diagnose and calibrate build on this and nothing else; a
test may stand in for it with arithmetic."""

from __future__ import annotations

from ..dem.experiments import EXPERIMENTS, MEASURED_BY
from ..dem import RUN_TIMEOUT_S
from ..dem.sweep import prediction_sem, run_queue, run_sweep


class Runs:
    """The runs behind a prediction: all of them, those that gave no number, and each point's
    (mixture, experiment) statuses (what a run that gave no number ended in: no_flow, ...)."""

    def __init__(self, results):
        self.runs = [st for r in results for st in r.runs]
        self.failed = [st for r in results for st in r.failed]
        self.by_point: dict = {}
        for r in results:
            for rendered, st in zip(r.planned, r.runs):
                self.by_point.setdefault((rendered.meta["mixture"], rendered.meta["experiment"]), []).append(st)

    def outcome(self, mixture: str, observable: str) -> str:
        """What the runs at a point say as an outcome: the failure they all ended in (no_flow,
        no_heap, ...), "a number" where one finished, "" where none ran."""
        runs = self.by_point.get((mixture, MEASURED_BY[observable]), [])
        if any(st.ok for st in runs):
            return "a number"
        failures = {st.failure or st.status for st in runs}
        return failures.pop() if len(failures) == 1 else ", ".join(sorted(failures))


def plan_of(points_or_meas) -> dict:
    """experiment -> the mixtures where one of its observables was measured (a repose run only
    where an angle was measured: the funnel of a fines-rich mixture is the dearest run there is)."""
    out: dict = {}
    for r in points_or_meas.itertuples():
        exp = MEASURED_BY[r.observable]
        out.setdefault(exp, [])
        if r.mixture not in out[exp]:
            out[exp].append(r.mixture)
    return out


def predictions_of(results) -> dict:
    """(mixture, observable) -> (value, sem) from a sweep's results table, each observable from
    the experiment that measures it (MEASURED_BY); a mean without a number is no prediction. The
    sem is the replicates' and the runs' own errors together (dem/sweep.py prediction_sem)."""
    out = {}
    for r in results.itertuples():
        if r.experiment == MEASURED_BY.get(r.observable) and r.value == r.value:
            out[(r.mixture, r.observable)] = (float(r.value), prediction_sem(r.sem, getattr(r, "within_sem", None)))
    return out


def prefetch(case, requests, *, resolution: str, jobs: int, replicates, timeout_s: float = RUN_TIMEOUT_S):
    """Run (or find cached) several models' plans as one queue, the dearest run first
    (dem/sweep.py run_queue): ``requests`` are (settings, name, plan); predict then finds them
    cached. Returns the queue's result (how busy the cores were)."""
    return run_queue(case, queue_requests(case, requests), resolution=resolution, replicates=replicates, jobs=jobs,
                     timeout_s=timeout_s)


def queue_requests(case, requests) -> list:
    """(settings, name, plan) requests as run_queue's (settings, name, [experiment], mixtures),
    one per experiment, in the case's order of mixtures."""
    order = list(case.mixtures)
    return [(settings, name, [exp], sorted(plan[exp], key=order.index)) for settings, name, plan in requests
            for exp in sorted(plan, key=list(EXPERIMENTS).index)]


def predict(case, settings, name: str, plan: dict, *, resolution: str, jobs: int, replicates,
            timeout_s: float = RUN_TIMEOUT_S) -> tuple[dict, Runs]:
    """Run (or find cached) the model ``settings`` under ``name`` for the plan; (predictions, runs).
    Only the plan's points: the sweep folder's table also keeps earlier sweeps' mixtures."""
    order = list(case.mixtures)
    pred, results = {}, []
    for exp in sorted(plan, key=list(EXPERIMENTS).index):
        res = run_sweep(case, [exp], sorted(plan[exp], key=order.index), resolution=resolution, jobs=jobs,
                        settings=settings, model=name, replicates=replicates, timeout_s=timeout_s)
        pred.update(predictions_of(res.own_results()))
        results.append(res)
    return pred, Runs(results)
