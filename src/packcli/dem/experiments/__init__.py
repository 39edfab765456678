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

MEASURED_BY = {"bulk_pf": TAP.name, "tap_pf": TAP.name, "hausner_ratio": TAP.name, "repose_deg": REPOSE.name}


def experiment(name: str, field: str = "--experiment") -> Experiment:
    if name not in EXPERIMENTS:
        raise InputError(f"unknown experiment {name!r} (known: {', '.join(EXPERIMENTS)})", field=field)
    return EXPERIMENTS[name]


def read_results(folder: Path, meta: dict) -> dict:
    """A finished run's observables, read by its experiment."""
    return EXPERIMENTS[meta["experiment"]].read_results(Path(folder), meta)


__all__ = ["EXPERIMENTS", "MEASURED_BY", "Experiment", "experiment", "read_results"]
