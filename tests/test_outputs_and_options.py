"""Outputs all or none and never over an input; options and values that used to be accepted or
to end in a traceback; model and mixture names that shared folders; a sweep folder in a bad
state. Each is one line, exit status 2, nothing written."""

import shutil

import pandas as pd
import pytest

from packcli.cli import main

from conftest import DEM_CASE, PAPER_CASE, one_line_error


def _one_line(res, code=2):
    return one_line_error(res.exit_code, res.stderr, code)


@pytest.fixture
def paper(tmp_path):
    dst = tmp_path / "paper"
    shutil.copytree(PAPER_CASE, dst, ignore=shutil.ignore_patterns("results"))
    return dst


@pytest.fixture
def small(tmp_path):
    dst = tmp_path / "small"
    shutil.copytree(DEM_CASE, dst)
    return dst


# ---------------------------------------------------------------- never over an input
def test_outputs_never_replace_an_input_of_the_case(runner, paper, small):
    before = {p: p.read_bytes() for p in (paper / "case.toml", paper / "measurements.csv", small / "case.toml")}
    assert runner.invoke(main, ["compare", str(paper), "--model", "table:edem", "--no-plot"]).exit_code == 0
    for args in (["history", str(paper), "-o", str(paper / "case.toml")],
                 ["report", str(paper), "-o", str(paper / "measurements.csv")],
                 ["report", str(paper), "-o", str(paper / "models" / "baseline_adhesion_eepa.toml")],
                 ["synth", str(small), "--truth", "baseline", "-o", str(small / "case.toml")],
                 ["synth", str(small), "--truth", "baseline", "-o", str(small / "measurements.csv")]):
        line = _one_line(runner.invoke(main, args))
        assert "is an input file of the case" in line, line
    assert before == {p: p.read_bytes() for p in before}
    assert not (small / "results").exists()


@pytest.mark.parametrize("args, msg", [
    (["--observables", "tap_pf", "--repose-mixtures", "0:1"], "--repose-mixtures: heap mixtures given, but neither repose_deg nor flow_coefficient"),
    (["--repose-mixtures", "0:1,2:1"], "--repose-mixtures: '2:1' is not a mixture of the case"),
    (["--observables", "bulk_pf,tap_pf,hausner_ratio"], "--observables: hausner_ratio is tap_pf / bulk_pf: synthesise two"),
    (["--noise", "hausner_ratio=-1"], "--noise: noise must be >= 0"),
])
def test_synth_heap_mixtures_that_cannot_be_made_are_one_line_before_any_run(runner, small, args, msg):
    out = small / "synth.csv"
    line = _one_line(runner.invoke(main, ["synth", str(small), "--truth", "baseline", "-o", str(out)] + args))
    assert msg in line, line
    assert not out.exists() and not (small / "results").exists()


def test_a_comparison_folder_is_written_all_or_none(runner, paper, tmp_path):
    out = tmp_path / "out"
    (out / "metrics.json").mkdir(parents=True)
    line = _one_line(runner.invoke(main, ["compare", str(paper), "--model", "table:edem", "-o", str(out)]))
    assert "metrics.json: is a directory" in line
    assert sorted(p.name for p in out.iterdir()) == ["metrics.json"]  # no points.csv, no figure, no temporaries
    assert not (paper / "results").exists()  # and no ledger entry, no ledger made


@pytest.mark.parametrize("ledger", ["garbage", "directory"])
def test_a_ledger_that_is_not_one_stops_the_comparison_before_it_writes(runner, paper, tmp_path, ledger):
    path = paper / "results" / "ledger.sqlite"
    path.parent.mkdir(parents=True)
    if ledger == "garbage":
        path.write_bytes(b"this is not a database\n" * 100)
    else:
        path.mkdir()
    out = tmp_path / "out"
    line = _one_line(runner.invoke(main, ["compare", str(paper), "--model", "table:edem", "-o", str(out)]))
    assert "ledger.sqlite: is not a packcli error ledger" in line
    assert not out.exists()
    # history and report say the same, in one line
    assert "is not a packcli error ledger" in _one_line(runner.invoke(main, ["history", str(paper)]))


@pytest.mark.parametrize("target", ["/proc/1/x/out", "link/out"])
def test_an_unwritable_output_is_one_line(runner, paper, tmp_path, target):
    (tmp_path / "link").symlink_to("/proc/1")
    out = target if target.startswith("/") else str(tmp_path / target)
    line = _one_line(runner.invoke(main, ["compare", str(paper), "--model", "table:edem", "--no-ledger", "-o", out]))
    assert "cannot be written" in line or "is a directory" in line


# ---------------------------------------------------------------- options and values
@pytest.mark.parametrize("args, expect", [
    (["--experiments", ","], "--experiments"),
    (["--experiments", "tap,,repose"], "has an empty item"),
    (["--mixtures", " , "], "--mixtures"),
    (["--mixtures", "1:0,1:0"], "'1:0' is given twice"),
    (["--experiments", "tap,tap"], "'tap' is given twice"),
])
def test_sweep_lists_must_name_each_item_once(runner, small, args, expect):
    line = _one_line(runner.invoke(main, ["sweep", str(small), *args]))
    assert expect in line
    assert not (small / "results").exists()


def test_the_library_refuses_a_mixture_twice_too(small):
    from packcli.case.loader import load_case
    from packcli.dem.sweep import plan
    from packcli.errors import InputError

    with pytest.raises(InputError, match="each item once"):
        plan(load_case(small), ["tap"], ["1:0", "1:0"], resolution="quick")


def test_a_run_whose_cost_is_out_of_all_proportion_is_refused_with_its_cost(runner, small, tmp_path):
    text = (small / "case.toml").read_text()
    text = text.replace("max_settle_time_s = 1.0", "max_settle_time_s = 100.0").replace(
        "youngs_modulus_pa = 5e6", "youngs_modulus_pa = 1e12")
    (small / "case.toml").write_text(text)
    line = _one_line(runner.invoke(main, ["render", str(small), "--experiment", "tap", "--mixture", "1:1",
                                          "--resolution", "quick", "-o", str(tmp_path / "r")]))
    assert "dem.max_particle_steps" in line and "particle-steps" in line and "days on one core" in line
    assert not (tmp_path / "r").exists()


def test_model_names_are_lower_case(runner, small):
    assert "model names are lower case" in _one_line(runner.invoke(main, ["compare", str(small), "--model",
                                                                          "dem:model=BASELINE"]))
    (small / "models").mkdir()
    (small / "models" / "Cohesive.toml").write_text("[effects.cohesion]\ncohesion_energy_density = 1e4\n")
    line = _one_line(runner.invoke(main, ["sweep", str(small), "--model", "Cohesive"]))
    assert "model names are lower case" in line and not (small / "results").exists()


@pytest.mark.parametrize("text, expect", [
    ("[effects.psd_width]\nclasses_per_powder = 2.5\n", "effects.psd_width.classes_per_powder: must be a whole number"),
    ("[effects.cohesion]\ncohesion_energy_density = " + "9" * 400 + "\n", "must be finite (got 99999"),
    ("[contact]\nfriction = nan\n", "contact.friction: must be finite"),
    ("[effects.psd_tails]\ntail_mass = 0.3\n", "effects.psd_tails.tail_mass: 0.3 1 is outside the physical range 0.001..0.1"),
])
def test_bad_model_files(runner, small, text, expect):
    (small / "models").mkdir()
    (small / "models" / "bad.toml").write_text(text)
    line = _one_line(runner.invoke(main, ["sweep", str(small), "--model", "bad", "--experiments", "fill"]))
    assert expect in line, line
    assert not (small / "results").exists()


def test_calibrate_refuses_a_count_parameter(runner, small):
    line = _one_line(runner.invoke(main, ["calibrate", str(small), "--add", "psd_width", "--on", "tap_pf"]))
    assert "is a count, not a continuous parameter" in line


def test_mixture_labels_that_look_like_numbers_stay_labels(runner, small):
    text = (small / "case.toml").read_text().replace('"1:0" = [1, 0]', '"80" = [1, 0]').replace(
        '"0:1" = [0, 1]', '"08" = [0, 1]')
    (small / "case.toml").write_text(text)
    (small / "measurements.csv").write_text("mixture,observable,value,uncertainty\n80,tap_pf,0.62,\n08,tap_pf,0.60,\n")
    out = small / "results" / "dem" / "baseline" / "quick"
    out.mkdir(parents=True)
    rows = [{"mixture": m, "experiment": "tap", "observable": "tap_pf", "value": v, "sem": 0.001, "n": 2,
             "n_failed": 0} for m, v in (("80", 0.61), ("08", 0.58))]
    pd.DataFrame(rows).to_csv(out / "results.csv", index=False)
    res = runner.invoke(main, ["compare", str(small), "--model", "dem:resolution=quick", "--json", "--no-plot",
                               "-o", str(small / "cmp")])
    assert res.exit_code == 0, res.stderr
    pts = pd.read_csv(small / "cmp" / "points.csv", dtype={"mixture": str})
    got = dict(zip(pts.mixture, pts.predicted))
    assert got == {"80": 0.61, "08": 0.58}


# ---------------------------------------------------------------- a sweep folder in a bad state
@pytest.mark.parametrize("damage, expect", [
    ("lock_dir", ".lock: the sweep's lock file cannot be opened"),
    ("runs_file", "runs: is a file where packcli keeps a folder"),
    ("garbled_runs", "runs.csv: is not a packcli runs.csv"),
    ("garbled_results", "results.csv: is not a packcli results.csv"),
])
def test_a_damaged_sweep_folder_is_one_line_before_anything_runs(runner, small, damage, expect):
    folder = small / "results" / "dem" / "baseline" / "quick"
    folder.mkdir(parents=True)
    if damage == "lock_dir":
        (folder / ".lock").mkdir()
    elif damage == "runs_file":
        (folder / "runs").write_text("x")
    elif damage == "garbled_runs":
        (folder / "runs.csv").write_bytes(b"\x00\x01garbage\n\"unclosed,\n")
    else:
        (folder / "results.csv").write_text("what,ever\n1,2\n")
    line = _one_line(runner.invoke(main, ["sweep", str(small), "--experiments", "fill", "--mixtures", "1:0",
                                          "--resolution", "quick"]))
    assert expect in line, line
    runs = folder / "runs"
    assert not runs.is_dir() or not any(runs.iterdir())
