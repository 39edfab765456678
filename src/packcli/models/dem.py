"""The DEM as a model: the observables of a finished ``packcli sweep``, read from its
results table. Failed and unsettled runs were already left out of the means; a mixture with no
finished run has no prediction. Options: ``resolution=`` (which sweep), ``model=`` (which DEM
model's sweep), ``pf=bulk|core`` (which packing-fraction estimator stands for the measured one).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from .base import predictions


@dataclass
class DemResults:
    resolution: str = "default"
    model: str = "baseline"
    pf: str = "bulk"

    OPTIONS = {"resolution": ("quick", "default", "fine"), "model": None, "pf": ("bulk", "core")}

    @property
    def name(self) -> str:
        parts = [f"{k}={v}" for k, v, d in (("model", self.model, "baseline"), ("resolution", self.resolution, "default"),
                                             ("pf", self.pf, "bulk")) if v != d]
        return "dem" + (":" + ",".join(parts) if parts else "")

    def predict(self, case):
        from ..dem.experiments import EXPERIMENTS, MEASURED_BY
        from ..dem.models import check_model_name
        from ..dem.sweep import prediction_sem, read_table, sweep_dir

        check_model_name(self.model)
        path = sweep_dir(case, self.model, self.resolution) / "results.csv"
        if not path.exists():
            raise InputError(f"no DEM results at {path}: run `packcli sweep {case.root} --resolution "
                             f"{self.resolution}` first", field="--model")
        df = read_table(path)
        want = {"bulk_pf": "bulk_core_pf" if self.pf == "core" else "bulk_pf",
                "tap_pf": "tap_core_pf" if self.pf == "core" else "tap_pf", "repose_deg": "repose_deg",
                "hausner_ratio": "hausner_ratio", "flow_coefficient": "flow_coefficient"}
        recs = []
        for obs, col in want.items():
            rows = df[(df.observable == col) & df.value.notna()]
            # a tap run also measures bulk_pf; prefer the experiment listed first (fill) where both exist
            rows = rows.sort_values("experiment", key=lambda s: s.map(list(EXPERIMENTS).index), kind="stable")
            for r in rows.drop_duplicates("mixture").itertuples():
                # the prediction's error: its replicates' scatter and its runs' own errors (a
                # heap's sector scatter, a bed's spread over columns), as diagnose weighs it
                sigma = prediction_sem(r.sem, getattr(r, "within_sem", None))
                recs.append(dict(mixture=r.mixture, observable=obs, value=float(r.value), sem=r.sem, n_runs=int(r.n),
                                 sigma=sigma,
                                 note=f"{int(r.n)} run(s)" + (f", {int(r.n_failed)} failed" if r.n_failed else "")))
        # outcomes that are not numbers: every repose run of a mixture arched over the orifice
        runs_path = path.parent / "runs.csv"
        if runs_path.exists():
            runs = read_table(runs_path)
            rep = runs[runs.experiment == MEASURED_BY["repose_deg"]]
            for mix, g in rep.groupby("mixture"):
                if len(g) and (g.failure.astype(object).fillna("") == "no_flow").all():
                    recs.append(dict(mixture=mix, observable="repose_deg", value=float("nan"), outcome="no_flow",
                                     note=f"{len(g)} run(s), all no flow"))
        if not recs:
            raise InputError(f"the DEM results at {path} hold no finished run", field="--model")
        return predictions(recs)
