"""The error ledger: appended by every compare, read by history, safe under concurrent writers."""

import shutil
import threading

import pytest

from packcli.cli import main

from conftest import PAPER_CASE


@pytest.fixture
def case(tmp_path):
    d = tmp_path / "case"
    shutil.copytree(PAPER_CASE, d, ignore=shutil.ignore_patterns("results"))
    return d


def test_compare_appends_and_history_shows_the_error_falling(runner, case):
    for model in ("table:desmond", "lpm", "cpm:classes=8"):
        res = runner.invoke(main, ["compare", str(case), "--model", model, "--no-plot"])
        assert res.exit_code == 0, res.stderr
    res = runner.invoke(main, ["history", str(case)])
    assert res.exit_code == 0, res.stderr
    rows = [l for l in res.output.splitlines() if "tap_pf" in l]
    rmse = [float(l.split()[-2]) for l in rows]
    assert [l.split()[2] for l in rows] == ["table:desmond", "lpm", "cpm:classes=8"]
    assert rmse[0] == pytest.approx(7.70, abs=0.01) and rmse[0] > rmse[1] > rmse[2]
    png = case / "results" / "history.png"
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_no_ledger_option_and_empty_history(runner, case):
    res = runner.invoke(main, ["compare", str(case), "--model", "lpm", "--no-plot", "--no-ledger"])
    assert res.exit_code == 0
    res = runner.invoke(main, ["history", str(case)])
    assert "ledger is empty" in res.output


def test_concurrent_appends_are_all_kept(case):
    from packcli import ledger
    from packcli.case.loader import load_case
    from packcli.compare import compare
    from packcli.models.registry import parse_model

    c = load_case(case)
    result = compare(c, [parse_model("lpm"), parse_model("cpm")])

    def add():
        for _ in range(10):
            ledger.append(c, result, command="test")

    assert at_once(add, 4) == []
    df = ledger.read(c)
    assert df.entry.nunique() == 40 and len(df) == 80  # 2 models x 1 observable per entry


def test_report_is_one_self_contained_page(runner, case):
    for model in ("table:desmond", "cpm:classes=8"):
        runner.invoke(main, ["compare", str(case), "--model", model, "--no-plot"])
    res = runner.invoke(main, ["report", str(case)])
    assert res.exit_code == 0, res.stderr
    page = (case / "results" / "report.html").read_text()
    assert page.startswith("<!doctype html>") and page.count("data:image/png;base64,") >= 4
    assert "Residual map" in page and "Error ledger" in page and "cpm:classes=8" in page
    assert "src=\"http" not in page  # nothing fetched from elsewhere


def test_commands_that_open_a_new_ledger_at_once_all_get_it(tmp_path):
    """Switching a new ledger to WAL needs it alone and SQLite does not wait for that: before the
    retry, 5 of 60 starts of 8 commands at once told one of them it was "not a packcli error
    ledger (database is locked)"."""
    from packcli import ledger

    for rep in range(30):
        path = tmp_path / f"r{rep}" / "ledger.sqlite"
        errors = at_once(lambda: ledger._connect(path).close(), 8)
        assert errors == [], (rep, errors)


def at_once(work, n: int) -> list:
    """Run ``work`` on n threads released together; the exceptions they raised."""
    barrier, errors = threading.Barrier(n), []

    def one():
        barrier.wait()
        try:
            work()
        except Exception as exc:  # pragma: no cover - reported by the caller
            errors.append(exc)

    threads = [threading.Thread(target=one) for _ in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return errors
