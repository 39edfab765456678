"""Every command through click's CliRunner: output, files written, JSON, and the error paths."""

import json

import pytest

from packcli.cli import main

from conftest import DATA, PAPER_CASE


def _commands(group, prefix=()):
    import click

    for name, cmd in group.commands.items():
        yield prefix + (name,), cmd
        if isinstance(cmd, click.Group):
            yield from _commands(cmd, prefix + (name,))


def test_every_command_has_help_text(runner):
    names = []
    for path, cmd in _commands(main):
        assert cmd.help and len(cmd.help.strip()) > 20, path
        res = runner.invoke(main, [*path, "--help"])
        assert res.exit_code == 0, res.output
        assert "Usage:" in res.output
        names.append(path[0])
    assert {"check", "psd", "compare", "magnetic"} <= set(names)


def test_check_paper_case(runner):
    res = runner.invoke(main, ["check", str(PAPER_CASE)])
    assert res.exit_code == 0, res.output
    assert "fe-amorphous-bimodal" in res.output and res.output.strip().endswith("ok")


def test_check_json(runner):
    res = runner.invoke(main, ["check", str(PAPER_CASE), "--json"])
    info = json.loads(res.output)
    assert info["mixtures"][0] == "8:0" and info["measurements"] == 11


def test_psd_shows_ours_beside_table(runner):
    res = runner.invoke(main, ["psd", str(PAPER_CASE)])
    assert res.exit_code == 0, res.output
    assert "table:" in res.output and "-0.0176" in res.output
    js = json.loads(runner.invoke(main, ["psd", str(PAPER_CASE), "--json"]).output)
    assert len(js["mixtures"]) == 9 and js["mixtures"][0]["table_polydispersity"] == 0.63


def test_compare_writes_csv_json_png(runner, tmp_path):
    out = tmp_path / "cmp"
    res = runner.invoke(main, ["compare", str(PAPER_CASE), "--model", "table:desmond", "--model", "table:edem",
                               "-o", str(out), "--no-ledger"])
    assert res.exit_code == 0, res.output
    assert "RMSE 7.70" in res.output and "RMSE 2.95" in res.output
    assert "optimum measured 5:3, predicted 6:2" in res.output
    import pandas as pd

    pts = pd.read_csv(out / "points.csv")
    assert set(pts.model) == {"table:desmond", "table:edem"}
    assert {"mixture", "observable", "measured", "sigma", "predicted", "residual", "z", "flag"} <= set(pts.columns)
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["models"]["table:edem"]["tap_pf"]["optimum_predicted"] == "5:3"
    png = (out / "tap_pf.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert (out / "repose_deg.png").exists()
    assert not list(out.glob(".*tmp*"))  # atomic writes leave no temporaries


def test_compare_json_goes_to_stdout(runner, tmp_path):
    res = runner.invoke(main, ["compare", str(PAPER_CASE), "--model", "desmond:moments=table", "--json",
                               "--no-plot", "-o", str(tmp_path / "o"), "--no-ledger"])
    assert res.exit_code == 0
    doc = json.loads(res.output)
    assert doc["models"]["desmond:moments=table"]["tap_pf"]["n_out_of_range"] == 9
    assert not (tmp_path / "o" / "tap_pf.png").exists()


def test_compare_default_folder_is_slugged(runner, tmp_path):
    import shutil

    case = tmp_path / "case"
    shutil.copytree(PAPER_CASE, case, ignore=shutil.ignore_patterns("results"))
    res = runner.invoke(main, ["compare", str(case), "--model", "desmond:constants=dw2014", "--no-plot"])
    assert res.exit_code == 0, res.output
    outs = [p for p in (case / "results").iterdir() if p.is_dir()]
    assert [p.name for p in outs] == ["compare-desmond-constants-dw2014"]


def test_compare_own_measurements(runner, tmp_path):
    res = runner.invoke(main, ["compare", str(PAPER_CASE), "--measurements",
                               str(PAPER_CASE / "table2_tap_density.csv"), "--model", "table:desmond",
                               "--no-plot", "-o", str(tmp_path), "--no-ledger"])
    assert res.exit_code == 0, res.output
    assert "RMSE 7.7" in res.output


def test_magnetic_command(runner):
    res = runner.invoke(main, ["magnetic", str(PAPER_CASE)])
    assert res.exit_code == 0, res.output
    assert "does NOT match" in res.output and "consistent" in res.output
    js = json.loads(runner.invoke(main, ["magnetic", str(PAPER_CASE), "--json", "--model", "table:edem"]).output)
    assert js["summary"]["source"] == "table:edem"


@pytest.mark.parametrize("args, expect", [
    (["compare", str(PAPER_CASE), "--model", "nosuch"], "--model: unknown model 'nosuch'"),
    (["compare", str(PAPER_CASE), "--model", "table:nosuch"], "no tabulated model 'nosuch'"),
    (["compare", str(PAPER_CASE), "--model", "desmond:moments=magic"], "moments must be one of"),
    (["compare", str(PAPER_CASE), "--model", "desmond:colour=red"], "has no option 'colour'"),
    (["compare", str(PAPER_CASE), "--model", "desmond:constants=nosuch"], "no Desmond constant set 'nosuch'"),
    (["compare", "/nonexistent/case", "--model", "desmond"], "case file not found"),
    (["magnetic", str(PAPER_CASE), "--reference", "9:9"], "--reference: '9:9' is not a mixture"),
    (["check", str(DATA / "bad_cases" / "ratios_all_zero.toml")], "mass ratios are all zero"),
    (["compare", str(PAPER_CASE), "--model", "lpm:f=nan/nan/nan"], "f must be between 0 and 20 (got nan/nan/nan)"),
    (["compare", str(PAPER_CASE), "--model", "lpm:g=1/-1e300/1"], "g must be between 0 and 20"),
    (["compare", str(PAPER_CASE), "--model", "lpm:f=0.5/5/1"], "makes the interaction function leave 0..1"),
    (["compare", str(PAPER_CASE), "--model", "cpm:K=nan"], "K must be between"),
    (["compare", str(PAPER_CASE), "--model", "table:edem,wall_mm=inf"], "wall_mm must be between"),
    (["calibrate", str(PAPER_CASE), "--add", "glue", "--on", "repose_deg"], "--add: unknown effect 'glue'"),
    (["diagnose", str(PAPER_CASE), "--candidates", "shape,glue"], "--candidates: unknown effect 'glue'"),
    (["calibrate", str(PAPER_CASE), "--add", "shape", "--on", "repose_deg", "--json"], "--json: goes with --dry-run"),
])
def test_error_paths_one_line_exit_2(runner, tmp_path, args, expect):
    if args[0] == "compare":
        args = args + ["-o", str(tmp_path / "out")]
    res = runner.invoke(main, args)
    assert res.exit_code == 2, (res.output, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    assert expect in lines[0]
    assert "Traceback" not in res.stderr + res.output
    assert not (tmp_path / "out").exists()


def test_missing_model_option_is_a_usage_error(runner):
    res = runner.invoke(main, ["compare", str(PAPER_CASE)])
    assert res.exit_code == 2 and "--model" in res.stderr


@pytest.mark.parametrize("args, expect, code", [
    (["render", str(DATA / "dem_case"), "--experiment", "tap", "--mixture", "9:9", "-o", "{tmp}/r"],
     "--mixture: '9:9' is not a mixture", 2),
    (["run", "{tmp}"], "not a rendered run folder", 2),
    (["analyse", "{tmp}"], "not a rendered run folder", 2),
    (["sweep", str(DATA / "dem_case"), "--experiments", "pour"], "--experiments: unknown experiment 'pour'", 2),
    (["sweep", str(DATA / "dem_case"), "--mixtures", "2:1"], "--mixtures: '2:1' is not a mixture", 2),
    (["calibrate", str(DATA / "dem_case"), "--add", "cohesion", "--on", "repose_deg", "--bounds", "5e4,1e4"],
     "'--bounds': '5e4,1e4' is not LO,HI with LO < HI", 2),
    (["calibrate", str(DATA / "dem_case"), "--add", "cohesion", "--on", "repose_deg", "--bounds", "1e4,nan"],
     "is not LO,HI", 2),
    (["calibrate", str(DATA / "dem_case"), "--add", "cohesion", "--on", "repose_deg", "--bounds", "1e4,1e9"],
     "--bounds: bounds must be positive and lie in the physical range 0..1e+06", 2),
    # several effects fitted together: enough points for their parameters, each its own default range
    (["calibrate", str(DATA / "dem_case"), "--add", "cohesion,rolling_resistance", "--on", "repose_deg"],
     "--on: 2 effects need at least 2 calibration points; the measured repose_deg give 1", 2),
    (["calibrate", str(DATA / "dem_case"), "--add", "cohesion,rolling_resistance", "--on", "tap_pf", "--bounds",
      "1e4,5e4"], "--bounds: --bounds sets one effect's range; with several effects each searches its own", 2),
    (["calibrate", str(DATA / "dem_case"), "--add", "cohesion,cohesion", "--on", "tap_pf"],
     "'cohesion' is given twice", 2),
    # seeds at named points: each names an experiment and a mixture of the case, once
    (["sweep", str(DATA / "dem_case"), "--replicates-at", "pour/0:1=4"], "--replicates-at: unknown experiment 'pour'",
     2),
    (["sweep", str(DATA / "dem_case"), "--replicates-at", "repose/2:1=4"], "--replicates-at: '2:1' is not a mixture",
     2),
    (["sweep", str(DATA / "dem_case"), "--replicates-at", "repose0:1=4"], "is not EXPERIMENT/MIXTURE=N", 2),
    (["sweep", str(DATA / "dem_case"), "--replicates-at", "repose/0:1=0"], "with N from 1 to 100", 2),
    (["calibrate", str(DATA / "dem_case"), "--add", "cohesion", "--on", "repose_deg", "--replicates-at",
      "repose/0:1=4", "--replicates-at", "repose/0:1=2"], "--replicates-at: repose/0:1 is given twice", 2),
])
def test_dem_command_errors(runner, tmp_path, args, expect, code):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    res = runner.invoke(main, args)
    assert res.exit_code == code, (res.output, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and expect in lines[0] and "Traceback" not in res.stderr


def test_analyse_of_a_folder_never_run_gives_no_numbers(runner, tmp_path):
    res = runner.invoke(main, ["render", str(DATA / "dem_case"), "--experiment", "fill", "--mixture", "1:1",
                               "--resolution", "quick", "-o", str(tmp_path / "r")])
    assert res.exit_code == 0
    res = runner.invoke(main, ["analyse", str(tmp_path / "r")])
    lines = res.stderr.strip().splitlines()
    assert res.exit_code == 1 and len(lines) == 1 and "no finished run to analyse" in lines[0]
    assert res.stdout == ""
    # render refuses to overwrite a folder with files in it
    res = runner.invoke(main, ["render", str(DATA / "dem_case"), "--experiment", "fill", "--mixture", "1:1",
                               "-o", str(tmp_path / "r")])
    assert res.exit_code == 2 and "not an empty folder" in res.stderr


def test_render_of_a_model_writes_the_deck_its_sweep_runs(runner, tmp_path):
    """render --model: the model's deck (its effect in it), under the run id its sweep plans, so a
    deck run by hand is the sweep's run; the baseline's deck is another."""
    import shutil

    case = tmp_path / "case"
    shutil.copytree(DATA / "dem_case", case)
    (case / "models").mkdir()
    (case / "models" / "rolling.toml").write_text(
        '[model]\ndescription = "rolling"\n[effects.rolling_resistance]\ncoefficient = 0.45\n')
    meta = {}
    for model in ("baseline", "rolling"):
        res = runner.invoke(main, ["render", str(case), "--experiment", "tap", "--mixture", "1:1", "--resolution",
                                   "quick", "--model", model, "-o", str(tmp_path / model)])
        assert res.exit_code == 0, res.output
        meta[model] = json.loads((tmp_path / model / "meta.json").read_text())
        res = runner.invoke(main, ["sweep", str(case), "--experiments", "tap", "--mixtures", "1:1", "--resolution",
                                   "quick", "--replicates", "1", "--model", model, "--dry-run", "--json"])
        assert res.exit_code == 0, res.output
        assert [r["run_id"] for r in json.loads(res.output)["runs"]] == [meta[model]["run_id"]]
    assert meta["baseline"]["run_id"] != meta["rolling"]["run_id"]
    decks = {m: (tmp_path / m / "in.deck").read_text() for m in meta}
    assert "0.45" in decks["rolling"] and "0.45" not in decks["baseline"]
    res = runner.invoke(main, ["render", str(case), "--experiment", "tap", "--mixture", "1:1", "--model", "nosuch",
                               "-o", str(tmp_path / "nosuch")])
    assert res.exit_code == 2 and "--model" in res.stderr and "nosuch.toml" in res.stderr, res.stderr
    assert not (tmp_path / "nosuch").exists()


def test_case_makefile_reruns_only_what_changed(tmp_path):
    """make with real file dependencies: a second make does nothing; touching the measurements
    reruns the comparison, not the sweep (here only the analytic target, no LIGGGHTS needed)."""
    import shutil
    import subprocess

    case = tmp_path / "case"
    shutil.copytree(PAPER_CASE, case, ignore=shutil.ignore_patterns("results"))
    target = "results/compare-analytic/metrics.json"
    first = subprocess.run(["make", "-C", str(case), target], capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    assert "packcli compare" in first.stdout
    again = subprocess.run(["make", "-C", str(case), target], capture_output=True, text=True)
    assert "packcli" not in again.stdout and "up to date" in again.stdout
    import os
    import time

    time.sleep(1.1)
    os.utime(case / "measurements.csv")
    third = subprocess.run(["make", "-C", str(case), target], capture_output=True, text=True)
    assert "packcli compare" in third.stdout


def test_no_flow_is_an_outcome_not_a_number(runner, tmp_path):
    m = tmp_path / "m.csv"
    m.write_text("mixture,observable,value,uncertainty\n8:0,repose_deg,no_flow,\n0:8,repose_deg,25.4,1.59\n")
    res = runner.invoke(main, ["compare", str(PAPER_CASE), "--measurements", str(m), "--model", "table:edem",
                               "--no-plot", "-o", str(tmp_path / "o"), "--json", "--no-ledger"])
    assert res.exit_code == 0, res.stderr
    doc = json.loads(res.output)
    assert doc["models"]["table:edem"]["repose_deg"]["n"] == 1  # the number-less point is not in the metrics
    assert doc["outcomes"] == [{"model": "table:edem", "mixture": "8:0", "observable": "repose_deg",
                                "measured": "no_flow", "predicted": "43.02", "agree": False}]
    bad = tmp_path / "bad.csv"
    bad.write_text("mixture,observable,value\n8:0,tap_pf,no_flow\n")
    res = runner.invoke(main, ["compare", str(PAPER_CASE), "--measurements", str(bad), "--model", "table:edem",
                               "-o", str(tmp_path / "o2")])
    assert res.exit_code == 2 and "not a number ('no_flow')" in res.stderr


def test_dem_model_reports_no_flow_outcome(tmp_path):
    import shutil

    import pandas as pd

    from packcli.case.loader import load_case
    from packcli.compare import compare
    from packcli.models.registry import parse_model

    case_dir = tmp_path / "case"
    shutil.copytree(DATA / "dem_case", case_dir)
    (case_dir / "m.csv").write_text("mixture,observable,value,uncertainty\n0:1,repose_deg,no_flow,\n1:0,tap_pf,0.6,\n")
    out = case_dir / "results" / "dem" / "baseline" / "quick"
    out.mkdir(parents=True)
    pd.DataFrame([{"mixture": "1:0", "experiment": "tap", "observable": "tap_pf", "value": 0.61, "sem": 0.01, "n": 2,
                   "n_failed": 0},
                  {"mixture": "0:1", "experiment": "repose", "observable": "repose_deg", "value": float("nan"),
                   "sem": float("nan"), "n": 0, "n_failed": 2}]).to_csv(out / "results.csv", index=False)
    pd.DataFrame([{"experiment": "repose", "mixture": "0:1", "failure": "no_flow"}] * 2).to_csv(out / "runs.csv",
                                                                                               index=False)
    case = load_case(case_dir, [case_dir / "m.csv"])
    c = compare(case, [parse_model("dem:resolution=quick")])
    assert c.outcomes == [{"model": "dem:resolution=quick", "mixture": "0:1", "observable": "repose_deg",
                           "measured": "no_flow", "predicted": "no_flow", "agree": True}]
    assert c.metrics["dem:resolution=quick"]["tap_pf"]["n"] == 1


def test_atomic_writes_get_ordinary_permissions(tmp_path):
    # mkstemp's 0600 must not survive into a results file that colleagues read: the file gets
    # what the process's umask gives any new file
    from packcli import fileio

    p = fileio.write_text(tmp_path / "a.csv", "x\n")
    plain = tmp_path / "b.csv"
    plain.write_text("x\n")
    assert p.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777 == 0o666 & ~fileio._UMASK
