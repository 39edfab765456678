"""The DEM experiments: one module each (base.py says what an experiment is) and this registry.

``MEASURED_BY`` is the one map from an observable to the experiment whose runs the loop uses to
predict it: a tap run measures the bulk PF before it taps, so the loop needs no fill runs.
"""

from __future__ import annotations

from pathlib import Path

from ...errors import InputError
from .base import Experiment
from .fill import FILL
from .repose import REPOSE
from .tap import TAP

EXPERIMENTS: dict[str, Experiment] = {e.name: e for e in (FILL, TAP, REPOSE)}

MEASURED_BY = {"bulk_pf": TAP.name, "tap_pf": TAP.name, "hausner_ratio": TAP.name, "repose_deg": REPOSE.name,
               "flow_coefficient": REPOSE.name}


def experiment(name: str, field: str = "--experiment") -> Experiment:
    if name not in EXPERIMENTS:
        raise InputError(f"unknown experiment {name!r} (known: {', '.join(EXPERIMENTS)})", field=field)
    return EXPERIMENTS[name]


# Bumped whenever the same dumps would give other numbers or errors: a cached run read by an older
# analysis is read again (dem/runner.py execute). 2: a heap's error counts its sectors' line fits
# (analysis/repose.py). 3: the Hausner ratio's error from its bed's columns' own ratios (tap.py).
# 4: a tapped bed's crystalline share (tap.py, analysis/order.py). 5: a heap's flank is fitted
# outward of its crest only (analysis/repose.py: a heap with a crater), its crest recorded.
# 6: a run whose only unsettled stages are ones no number is read from (a tap between dumped
# taps: Experiment.stages_measured) gives its numbers; such runs recorded as not_settled are read.
# 7: a funnel run's sphere may be within its radius beyond the box (LIGGGHTS removes it at the next
# neighbour-list rebuild: analysis/checks.py); runs the analysis failed are read again too.
ANALYSIS_VERSION = 7


def read_results(folder: Path, meta: dict) -> dict:
    """A finished run's observables, read by its experiment."""
    return EXPERIMENTS[meta["experiment"]].read_results(Path(folder), meta)


def stages_measured(meta: dict) -> list[str]:
    """The stages of a run whose state at rest its numbers are read from."""
    return EXPERIMENTS[meta["experiment"]].stages_measured(meta["protocol"])


read_results.version = ANALYSIS_VERSION  # what the runner stamps on the statuses it reads
read_results.stages_measured = stages_measured  # which unsettled stages leave a run without numbers


__all__ = ["EXPERIMENTS", "MEASURED_BY", "Experiment", "experiment", "read_results"]
