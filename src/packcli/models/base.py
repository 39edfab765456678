"""What every model gives: a table of predictions, one row per (mixture, observable).

Columns: ``mixture``, ``observable``, ``value``, ``in_range`` (False where the model is used
outside the range it was fitted or derived for), ``anchored`` (True where the model was made to
reproduce that very measurement, e.g. a pure powder's PF that LPM and CPM take as input: such a
point is no test of the model), ``note`` and ``sigma``: the prediction's own 1-sigma error, in the
unit of ``value`` (a DEM sweep's: its replicates' scatter and its runs' own errors, dem/sweep.py
prediction_sem; 0 for a closed-form model or a table, which carry none of their own).
"""

from __future__ import annotations

import pandas as pd

PREDICTION_COLUMNS = ["mixture", "observable", "value", "in_range", "anchored", "note", "sigma"]


def predictions(records) -> pd.DataFrame:
    df = pd.DataFrame.from_records(records)
    for c, default in (("in_range", True), ("anchored", False), ("note", ""), ("sigma", 0.0)):
        if c not in df:
            df[c] = default
    return df[PREDICTION_COLUMNS + [c for c in df.columns if c not in PREDICTION_COLUMNS]]
