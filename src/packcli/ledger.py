"""The error ledger: every ``packcli compare`` appends what it measured, so the error can be
watched falling from model to model. An embedded SQLite database beside the case's results
(``CASE/results/ledger.sqlite``): each append is one transaction, so two processes appending at
once never corrupt it and a killed process leaves either its whole entry or none.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import sqlite3
import time
from pathlib import Path

from . import __version__
from .errors import InputError

SCHEMA = """
CREATE TABLE IF NOT EXISTS entries (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    created TEXT NOT NULL,
    packcli_version TEXT NOT NULL,
    case_id TEXT NOT NULL,
    measurements TEXT NOT NULL,      -- sha256 of the measurement rows compared
    command TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS metrics (
    entry INTEGER NOT NULL REFERENCES entries(id),
    model TEXT NOT NULL,
    details TEXT NOT NULL,           -- JSON: effects and parameter values, where the model has them
    observable TEXT NOT NULL,
    subset TEXT NOT NULL,            -- all | calibration | validation
    n INTEGER NOT NULL,
    rmse REAL, mae REAL, bias REAL, max_abs_residual REAL, chi2_per_point REAL,
    unit TEXT
);
"""


def ledger_path(case) -> Path:
    return case.results_dir() / "ledger.sqlite"


BUSY_TIMEOUT_S = 30.0


def _setup(con: sqlite3.Connection):
    """WAL mode and the schema. Switching to WAL needs the database to itself and SQLite does not
    wait for that (no busy handler): when several commands open a new ledger at once, the others
    get "database is locked" at once (measured: 5 of 60 starts of 8 at once). So that one is
    retried, up to the busy timeout; any other error is what it says."""
    deadline = time.monotonic() + BUSY_TIMEOUT_S
    while True:
        try:
            con.execute("PRAGMA journal_mode=WAL")
            con.executescript(SCHEMA)
            return
        except sqlite3.OperationalError as exc:
            if "locked" not in str(exc) or time.monotonic() > deadline:
                raise
            time.sleep(0.02)


def _connect(path: Path) -> sqlite3.Connection:
    """The ledger, created if absent; anything that is not a packcli ledger (a directory, a
    garbled file, another database) is one InputError naming it."""
    con = None
    try:
        if path.is_dir():
            raise sqlite3.OperationalError("a directory")
        path.parent.mkdir(parents=True, exist_ok=True)
        con = sqlite3.connect(path, timeout=BUSY_TIMEOUT_S)
        _setup(con)
        have = {r[1] for r in con.execute("PRAGMA table_info(metrics)")}
        if not {"entry", "model", "observable", "subset", "rmse"} <= have:
            raise sqlite3.DatabaseError("its metrics table is not packcli's")
        return con
    except (sqlite3.Error, OSError) as exc:
        if con is not None:
            con.close()
        raise InputError(f"is not a packcli error ledger ({str(exc)[:80]}): move it away to start a new one",
                         file=str(path)) from None


def check(case):
    """Before a command writes anything: the ledger it will append to is one. Reads only (an
    absent ledger is made by the append itself), so a command that then fails leaves nothing."""
    path = ledger_path(case)
    if not (path.exists() or path.is_symlink()):
        return
    try:
        if path.is_dir():
            raise sqlite3.OperationalError("a directory")
        con = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, timeout=BUSY_TIMEOUT_S)
        try:
            tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            have = {r[1] for r in con.execute("PRAGMA table_info(metrics)")}
        finally:
            con.close()
    except (sqlite3.Error, OSError) as exc:
        raise InputError(f"is not a packcli error ledger ({str(exc)[:80]}): move it away to start a new one",
                         file=str(path)) from None
    if tables and not {"entry", "model", "observable", "subset", "rmse"} <= have:
        raise InputError("is not a packcli error ledger (its metrics table is not packcli's): move it away to "
                         "start a new one", file=str(path))


def measurements_digest(case) -> str:
    m = case.measurements[["mixture", "observable", "value", "uncertainty"]].to_csv(index=False)
    return hashlib.sha256(m.encode()).hexdigest()[:16]


def append(case, comparison, *, command: str, details: dict | None = None, subset: str = "all") -> int:
    """Add one entry (one compare) with a metrics row per (model, observable)."""
    details = details or {}
    con = _connect(ledger_path(case))
    try:
        with con:  # one transaction
            cur = con.execute("INSERT INTO entries (created, packcli_version, case_id, measurements, command) "
                              "VALUES (?, ?, ?, ?, ?)",
                              (_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"), __version__,
                               case.id, measurements_digest(case), command))
            entry = cur.lastrowid
            for model, per_obs in comparison.metrics.items():
                for obs, m in per_obs.items():
                    con.execute("INSERT INTO metrics VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                                (entry, model, json.dumps(details.get(model, {}), sort_keys=True), obs, subset,
                                 m["n"], m["rmse"], m["mae"], m["bias"], m["max_abs_residual"], m["chi2_per_point"],
                                 m["unit"]))
        return entry
    finally:
        con.close()


def read(case):
    """All metrics rows joined with their entry, oldest first (a pandas DataFrame)."""
    import pandas as pd

    path = ledger_path(case)
    cols = ["entry", "created", "model", "details", "observable", "subset", "n", "rmse", "mae", "bias",
            "max_abs_residual", "chi2_per_point", "unit", "command", "packcli_version"]
    if not path.exists():
        return pd.DataFrame(columns=cols)
    con = _connect(path)
    try:
        return _read_sql(con, pd, path)
    finally:
        con.close()


def _read_sql(con, pd, path):
    try:
        return pd.read_sql_query(
            "SELECT m.entry, e.created, m.model, m.details, m.observable, m.subset, m.n, m.rmse, m.mae, m.bias, "
            "m.max_abs_residual, m.chi2_per_point, m.unit, e.command, e.packcli_version "
            "FROM metrics m JOIN entries e ON e.id = m.entry ORDER BY m.entry, m.rowid", con)
    except (sqlite3.Error, pd.errors.DatabaseError) as exc:
        raise InputError(f"is not a packcli error ledger ({str(exc)[:80]})", file=str(path)) from None


def history_figure(df, case_id: str):
    """RMSE of every (model, observable, subset) in the order the models were compared."""
    from .plots import plt

    obs = list(dict.fromkeys(df.observable))
    fig, axes = plt.subplots(len(obs), 1, figsize=(9, 3.2 * len(obs)), squeeze=False)
    for ax, o in zip(axes[:, 0], obs):
        g = df[df.observable == o].reset_index(drop=True)
        labels = [f"#{r.entry} {r.model}" + ("" if r.subset == "all" else f" ({r.subset})") for r in g.itertuples()]
        ax.plot(range(len(g)), g.rmse, "o-")
        ax.set_xticks(range(len(g)))
        ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=7)
        unit = g.unit.iloc[0] if len(g) else ""
        ax.set_ylabel(f"RMSE {o} [{'points' if unit == 'percentage points' else unit}]")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(f"{case_id}: error ledger", fontsize=10)
    fig.tight_layout()
    return fig
