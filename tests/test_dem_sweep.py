"""packcli sweep end to end with the real binary, then compare --model dem on its table."""

import json
import shutil

import pandas as pd
import pytest

from packcli.cli import main

pytestmark = pytest.mark.liggghts


@pytest.fixture(scope="module")
def swept(tmp_path_factory, liggghts):
    from click.testing import CliRunner
    from conftest import DEM_CASE

    case = tmp_path_factory.mktemp("sweep") / "case"
    shutil.copytree(DEM_CASE, case)
    runner = CliRunner()
    res = runner.invoke(main, ["sweep", str(case), "--experiments", "tap", "--mixtures", "1:0,0:1",
                               "--resolution", "quick", "--jobs", "2", "--quiet"])
    return case, res


def test_sweep_writes_tables_and_manifest(swept):
    case, res = swept
    assert res.exit_code == 0, res.output
    folder = case / "results" / "dem" / "baseline" / "quick"
    results = pd.read_csv(folder / "results.csv")
    assert set(results.mixture) == {"1:0", "0:1"}
    assert {"bulk_pf", "tap_pf", "hausner_ratio"} <= set(results.observable)
    manifest = json.loads((folder / "manifest.json").read_text())
    assert len(manifest["runs"]) == 2 and all(r["status"] == "finished" for r in manifest["runs"])
    runs = pd.read_csv(folder / "runs.csv")
    assert (runs.status == "finished").all()


def test_second_sweep_is_all_cached(swept):
    from click.testing import CliRunner

    case, _ = swept
    res = CliRunner().invoke(main, ["sweep", str(case), "--experiments", "tap", "--mixtures", "1:0,0:1",
                                    "--resolution", "quick", "--quiet", "--json"])
    assert res.exit_code == 0
    manifest = json.loads((case / "results" / "dem" / "baseline" / "quick" / "manifest.json").read_text())
    assert all(r["cached"] for r in manifest["runs"])


def test_a_measured_hausner_ratio_is_compared_with_each_bed_s_tap_over_bulk(swept, tmp_path):
    from click.testing import CliRunner

    case, _ = swept
    meas = tmp_path / "hausner.csv"
    meas.write_text("mixture,observable,value,uncertainty\n1:0,bulk_pf,0.50,0.005\n1:0,hausner_ratio,1.08,0.015\n"
                    "0:1,hausner_ratio,1.08,0.015\n")
    res = CliRunner().invoke(main, ["compare", str(case), "--measurements", str(meas), "--model", "dem:resolution=quick",
                                    "--no-plot", "-o", str(tmp_path / "cmp"), "--json"])
    assert res.exit_code == 0, res.output
    pts = pd.read_csv(tmp_path / "cmp" / "points.csv", dtype={"mixture": str})
    beds = {p.parent.name: json.loads(p.read_text())["result"]
            for p in (case / "results" / "dem" / "baseline").rglob("status.json")}
    for r in pts[pts.observable == "hausner_ratio"].itertuples():
        bed = next(b for name, b in beds.items() if name.startswith(f"tap-{r.mixture.replace(':', '-')}-"))
        assert r.predicted == pytest.approx(bed["tap_pf"] / bed["bulk_pf"], rel=1e-5)
    assert set(pts.observable) == {"bulk_pf", "hausner_ratio"} and len(pts) == 3


def test_compare_reads_the_sweep(swept, tmp_path):
    from click.testing import CliRunner

    case, _ = swept
    res = CliRunner().invoke(main, ["compare", str(case), "--model", "dem:resolution=quick", "--no-plot",
                                    "-o", str(tmp_path / "cmp"), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    m = doc["models"]["dem:resolution=quick"]["tap_pf"]
    assert m["n"] == 2


def test_compare_weighs_each_dem_point_by_its_own_error_too(swept, tmp_path):
    """Issue #14, noise in every comparison: a DEM point's z is its residual over the measurement's
    sigma and the prediction's own (one replicate: the run's within-run error) in quadrature, so a
    DEM point is not a miss for the noise of its own run; both sigmas are in points.csv."""
    import math

    from click.testing import CliRunner

    case, _ = swept
    out = tmp_path / "cmp"
    res = CliRunner().invoke(main, ["compare", str(case), "--model", "dem:resolution=quick", "--no-plot",
                                    "--no-ledger", "-o", str(out)])
    assert res.exit_code == 0, res.output
    pts = pd.read_csv(out / "points.csv")
    runs = pd.read_csv(case / "results" / "dem" / "baseline" / "quick" / "runs.csv").set_index("mixture")
    taps = pts[pts.observable == "tap_pf"]
    assert len(taps) == 2
    for r in taps.itertuples():
        own = runs.loc[r.mixture, "tap_pf_within_se"]  # the run's own error (one replicate)
        assert r.sigma_predicted == pytest.approx(own, rel=1e-4) and own > 0
        assert r.z == pytest.approx(r.residual / math.hypot(r.sigma, own), rel=1e-4)
        assert abs(r.z) < abs(r.residual / r.sigma)  # the run's noise counted: a smaller |z|


def test_compare_without_a_sweep_says_what_to_do(tmp_path):
    from click.testing import CliRunner
    from conftest import DEM_CASE

    case = tmp_path / "case"
    shutil.copytree(DEM_CASE, case)
    res = CliRunner().invoke(main, ["compare", str(case), "--model", "dem", "--no-plot", "-o", str(tmp_path / "o")])
    assert res.exit_code == 2 and "packcli sweep" in res.output + (res.stderr or "")


def test_dask_local_cluster_gives_the_same_table(swept, tmp_path):
    """The same sweep through a dask LocalCluster (real worker processes, real LIGGGHTS) gives the
    same results table as the local executor."""
    from click.testing import CliRunner

    case, _ = swept
    local = pd.read_csv(case / "results" / "dem" / "baseline" / "quick" / "results.csv")
    other = tmp_path / "case"
    shutil.copytree(case, other, ignore=shutil.ignore_patterns("results"))
    res = CliRunner().invoke(main, ["sweep", str(other), "--experiments", "tap", "--mixtures", "1:0,0:1",
                                    "--resolution", "quick", "--executor", "dask", "--jobs", "2", "--quiet"])
    assert res.exit_code == 0, res.output
    viadask = pd.read_csv(other / "results" / "dem" / "baseline" / "quick" / "results.csv")
    pd.testing.assert_frame_equal(local.drop(columns="sem"), viadask.drop(columns="sem"))
    manifest = json.loads((other / "results" / "dem" / "baseline" / "quick" / "manifest.json").read_text())
    assert not any(r["cached"] for r in manifest["runs"])  # really computed on the workers


def test_sweep_goes_on_past_a_failed_run_and_lists_it(tmp_path, monkeypatch, liggghts):
    """One deck crashes (a stand-in binary fails it; the others run the real LIGGGHTS): the sweep
    finishes the rest, lists the failure with its class, and the table has no number for it."""
    import os
    import stat
    from click.testing import CliRunner
    from conftest import DEM_CASE

    real = shutil.which("liggghts")
    wrapper = tmp_path / "liggghts-wrapper"
    wrapper.write_text(f'#!/bin/sh\nif grep -q "mixture 1-1" in.deck; then echo "ERROR: provoked failure"; exit 1; fi\n'
                       f'exec {real} "$@"\n')
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("PACKCLI_LIGGGHTS", str(wrapper))
    case = tmp_path / "case"
    shutil.copytree(DEM_CASE, case)
    res = CliRunner().invoke(main, ["sweep", str(case), "--experiments", "tap", "--mixtures", "1:0,1:1,0:1",
                                    "--resolution", "quick", "--quiet"])
    assert res.exit_code == 0, res.output
    assert "1 failed" in res.output and "FAILED tap-1-1" in res.output and "crashed" in res.output
    table = pd.read_csv(case / "results" / "dem" / "baseline" / "quick" / "results.csv")
    mixed = table[(table.mixture == "1:1") & (table.observable == "tap_pf")].iloc[0]
    assert mixed.n == 0 and mixed.n_failed == 1 and mixed.value != mixed.value  # NaN: no number
    others = table[(table.mixture != "1:1") & table.observable.isin(["bulk_pf", "tap_pf"])]
    assert len(others) == 4 and (others.n == 1).all()
    os.environ.pop("PACKCLI_LIGGGHTS", None)


def test_a_sweep_of_one_mixture_keeps_the_others(swept):
    from click.testing import CliRunner

    case, _ = swept
    folder = case / "results" / "dem" / "baseline" / "quick"
    before = pd.read_csv(folder / "results.csv")
    res = CliRunner().invoke(main, ["sweep", str(case), "--experiments", "tap", "--mixtures", "0:1",
                                    "--resolution", "quick", "--quiet"])
    assert res.exit_code == 0
    after = pd.read_csv(folder / "results.csv")
    assert set(after.mixture) == set(before.mixture) == {"1:0", "0:1"}


def test_each_run_carries_its_own_error_into_the_prediction(swept):
    """Issue #14: with one replicate the model's sigma was 0. A tap run's within-run errors (the
    poured bed's spread over its slabs, the compaction law's plateau SE or the tapped bed's slabs)
    are recorded per run and reach the prediction the loop uses, with no replicate scatter."""
    import json as _json

    from packcli.loop.predict import predictions_of

    case, _ = swept
    folder = case / "results" / "dem" / "baseline" / "quick"
    runs = pd.read_csv(folder / "runs.csv")
    results = pd.read_csv(folder / "results.csv")
    for r in runs.itertuples():
        res = _json.loads((folder / "runs" / r.run_id / "result.json").read_text())
        assert r.bulk_pf_within_se == pytest.approx(res["bulk_pf_sem"], rel=1e-5) and 0 < r.bulk_pf_within_se < 0.05
        tap_se = res["tap_pf_se"] if res["tap_pf_se"] is not None else res["tap_pf_last_sem"]
        assert r.tap_pf_within_se == pytest.approx(tap_se, rel=1e-5) and 0 < r.tap_pf_within_se < 0.05
    one = results[(results.observable == "bulk_pf")].set_index("mixture")
    assert (one.n == 1).all() and one["sem"].isna().all()  # one replicate: no scatter between replicates
    pred = predictions_of(results)
    for m in ("1:0", "0:1"):
        row = runs[runs.mixture == m].iloc[0]
        assert row.bulk_pf_within_se > 0 and pred[(m, "bulk_pf")][1] == pytest.approx(row.bulk_pf_within_se)


def test_predict_gives_the_plan_s_points_only(swept):
    """The sweep folder's table keeps earlier sweeps' mixtures (the fixture ran 1:0 and 0:1): a
    prediction for 0:1 alone is 0:1's, so that diagnose's "measurement that would separate them"
    never depends on what an earlier sweep left behind."""
    from packcli.case.loader import load_case
    from packcli.dem.models import load_model
    from packcli.loop.predict import predict

    case_dir, _ = swept
    case = load_case(case_dir)
    pred, runs = predict(case, load_model(case, "baseline").settings, "baseline", {"tap": ["0:1"]},
                         resolution="quick", jobs=1, replicates=None)
    table = pd.read_csv(case_dir / "results" / "dem" / "baseline" / "quick" / "results.csv")
    assert set(table.mixture) == {"1:0", "0:1"}  # the older point is still in the folder's table
    assert {m for m, _ in pred} == {"0:1"} and ("0:1", "tap_pf") in pred
    assert [st.ok for st in runs.runs] == [True]


def test_seeds_at_a_named_point_run_there_only_and_reuse_the_first_seeds_run(swept, tmp_path):
    """--replicates-at tap/0:1=2: a second seed at 0:1 alone (1:0 keeps one), the first seed's run
    found finished (the same deck under the same run id), and 0:1's row over both seeds."""
    from click.testing import CliRunner

    case = tmp_path / "case"
    shutil.copytree(swept[0], case)
    res = CliRunner().invoke(main, ["sweep", str(case), "--experiments", "tap", "--mixtures", "1:0,0:1",
                                    "--resolution", "quick", "--replicates-at", "tap/0:1=2", "--quiet", "--json"])
    assert res.exit_code == 0, res.output
    folder = case / "results" / "dem" / "baseline" / "quick"
    runs = pd.read_csv(folder / "runs.csv")
    assert sorted(runs.mixture) == ["0:1", "0:1", "1:0"] and (runs.status == "finished").all()
    manifest = json.loads((folder / "manifest.json").read_text())
    assert sum(not r["cached"] for r in manifest["runs"]) == 1  # only 0:1's second seed ran
    rows = pd.read_csv(folder / "results.csv").set_index(["mixture", "observable"])
    assert rows.loc[("0:1", "tap_pf"), "n"] == 2 and rows.loc[("1:0", "tap_pf"), "n"] == 1
    both = runs[runs.mixture == "0:1"].tap_pf
    assert rows.loc[("0:1", "tap_pf"), "value"] == pytest.approx(both.mean(), rel=1e-6)
    assert rows.loc[("0:1", "tap_pf"), "sem"] > 0  # two seeds scatter
