"""What every model gives: a table of predictions, one row per (mixture, observable).

Columns: ``mixture``, ``observable``, ``value``, ``in_range`` (False where the model is used
outside the range it was fitted or derived for), ``anchored`` (True where the model was made to
reproduce that very measurement, e.g. a pure powder's PF that LPM and CPM take as input: such a
point is no test of the model) and ``note``.
"""

from __future__ import annotations

import pandas as pd

PREDICTION_COLUMNS = ["mixture", "observable", "value", "in_range", "anchored", "note"]


def predictions(records) -> pd.DataFrame:
    df = pd.DataFrame.from_records(records)
    for c, default in (("in_range", True), ("anchored", False), ("note", "")):
        if c not in df:
            df[c] = default
    return df[PREDICTION_COLUMNS + [c for c in df.columns if c not in PREDICTION_COLUMNS]]
