"""A model that is a table: predictions somebody else made (the paper's Table 3 and Table 4),
read from the case's ``[models.tables.NAME]`` file in the measurement schema."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from .base import predictions


@dataclass
class TableModel:
    table: str

    @property
    def name(self) -> str:
        return f"table:{self.table}"

    def predict(self, case):
        if self.table not in case.tables:
            known = ", ".join(case.tables) or "none"
            raise InputError(f"the case has no tabulated model {self.table!r} (tables: {known})",
                             field="--model")
        t = case.tables[self.table]
        return predictions([dict(mixture=r.mixture, observable=r.observable, value=r.value, note=r.source)
                            for r in t.data.itertuples()])
