"""What a run costs before it runs: the speed probe (a real LIGGGHTS run, cached), the steps
forecast and its history, sweep --dry-run, and forecast beside measured in the manifest."""

import json
import math
import re
import shutil
from types import SimpleNamespace

import pytest

from packcli.cli import main
from packcli.dem.cost import (PRIOR_FALLS, Probe, drop_time, forecast, makespan, prior_steps, probe, speed_history,
                              spheres_per_particle, work_history)
from packcli.dem.runner import stage_chunks, work_done


# ---------------------------------------------------------------- arithmetic, no LIGGGHTS
def test_makespan_packs_largest_first():
    assert makespan([], 2) == 0.0
    assert makespan([5.0, 1.0, 1.0], 1) == 7.0  # one slot: the sum
    assert makespan([5.0, 1.0, 1.0], 8) == 5.0  # enough slots: the longest run
    # LPT's classic case: 3,3,2,2,2 on two slots gives 7 (the optimum is 6, within LPT's 4/3)
    assert makespan([2.0, 3.0, 2.0, 3.0, 2.0], 2) == 7.0


# a pour from 0.2 m: its fall time sqrt(2 z / g) = 0.2019 s, i.e. 20.19 chunks of 100 steps of 1e-4 s
GEOMETRY = {"insert_z_hi_m": 0.2}


def test_prior_steps_count_every_stage_in_fall_times_within_its_cap():
    assert drop_time(GEOMETRY) == pytest.approx((2 * 0.2 / 9.81) ** 0.5)
    chunks_per_fall = drop_time(GEOMETRY) / (100 * 1e-4)
    fill = math.ceil(PRIOR_FALLS[("tap", "fill")] * chunks_per_fall)
    tap = math.ceil(PRIOR_FALLS[("tap", "tap")] * chunks_per_fall)
    # a tap run: the pour and three taps, plus the insertion step
    assert prior_steps("tap", ["fill", "tap1", "tap2", "tap3"], 100, [1000] * 4, 1e-4, GEOMETRY) == \
        1 + 100 * (fill + 3 * tap)
    assert prior_steps("repose", ["heap"], 100, [10], 1e-4, GEOMETRY) == 1 + 100 * 10  # a cap below the prior wins
    # each stage within its own cap (a tap's is shorter than the pour's)
    assert prior_steps("tap", ["fill", "tap1", "tap2"], 100, [1000, 3, 3], 1e-4, GEOMETRY) == 1 + 100 * (fill + 6)
    # chunks twice as long: half as many, the same steps to within a chunk (a stage is a time, not a count)
    assert prior_steps("fill", ["fill"], 200, [1000], 1e-4, GEOMETRY) == pytest.approx(
        prior_steps("fill", ["fill"], 100, [1000], 1e-4, GEOMETRY), abs=200)


SPHERES = [{"mass_fraction": 1.0, "diameter_m": 1e-3, "spheres": 1}]


def _rendered(experiment="repose", particles=1000, chunk_steps=100, max_chunks=500, protocol=None, classes=SPHERES):
    setup = SimpleNamespace(experiment=experiment, mixture="1:0", seed=1, estimated_particles=particles, dt=1e-4,
                            chunk_steps=chunk_steps, max_chunks=max_chunks, stage_caps=[max_chunks],
                            protocol=protocol or {}, geometry=GEOMETRY)
    return SimpleNamespace(run_id="r", setup=setup, meta={"classes": classes})


def test_forecast_prices_particle_steps_at_the_probe_speed():
    p = Probe(particle_steps_per_s=1e6, startup_s=0.5, particles=0, steps=0, wall_time_s=0, measured="")
    f = forecast(_rendered(), {}, p)
    assert f.steps == prior_steps("repose", ["heap"], 100, [500], 1e-4, GEOMETRY) and f.basis == "prior"
    assert f.wall_s == pytest.approx(0.5 + 1000 * f.steps / 1e6)
    assert f.steps_cap == 1 + 500 * 100 and f.wall_cap_s == pytest.approx(0.5 + 1000 * f.steps_cap / 1e6)
    assert forecast(_rendered(), {}, None).wall_s is None  # no probe: steps known, seconds not


def test_a_rod_is_priced_as_its_spheres():
    # LIGGGHTS' loop lines count a clump's spheres as atoms, and the speeds are measured in them
    # (work_done): 1,000 rods of two spheres are 2,000 spheres' work, 1,000 particles
    p = Probe(particle_steps_per_s=1e6, startup_s=0.5, particles=0, steps=0, wall_time_s=0, measured="")
    rods = [{"mass_fraction": 1.0, "diameter_m": 1e-3, "spheres": 2}]
    sphere, rod = forecast(_rendered(), {}, p), forecast(_rendered(classes=rods), {}, p)
    assert (sphere.particles, sphere.spheres, rod.particles, rod.spheres) == (1000, 1000, 1000, 2000)
    assert rod.steps == sphere.steps and rod.wall_s - 0.5 == pytest.approx(2 * (sphere.wall_s - 0.5))
    # half the mass as rods of three spheres, twice the diameter of the single spheres: n ~ w / d^3,
    # so 1 rod to 8 spheres, (8 x 1 + 1 x 3) / 9 spheres a particle
    mixed = [{"mass_fraction": 0.5, "diameter_m": 1e-3}, {"mass_fraction": 0.5, "diameter_m": 2e-3, "spheres": 3}]
    assert spheres_per_particle(mixed) == pytest.approx(11 / 9)
    assert forecast(_rendered(classes=mixed, particles=900), {}, p).spheres == 1100


def test_history_scales_the_prior_once_it_has_enough_runs():
    prior = forecast(_rendered(), {}, None).steps
    assert forecast(_rendered(), {"repose": [0.5, 0.5]}, None).steps == prior  # two runs: not yet
    f = forecast(_rendered(), {"repose": [0.4, 0.5, 0.9]}, None)
    assert f.steps == round(prior * 0.5) and "3 runs" in f.basis  # the median ratio
    assert forecast(_rendered(), {"repose": [100.0] * 3}, None).steps == 1 + 500 * 100  # never past the cap


def _record(root, model, run, experiment, particle_steps, loop_s, status="finished"):
    folder = root / "dem" / model / "quick" / "runs" / run
    folder.mkdir(parents=True)
    (folder / "status.json").write_text(json.dumps({"status": status, "particle_steps": particle_steps,
                                                    "loop_time_s": loop_s}))
    (folder / "meta.json").write_text(json.dumps({"experiment": experiment}))


def test_speeds_come_from_the_models_own_runs_then_the_cases_and_price_the_seconds(tmp_path):
    case = SimpleNamespace(results_dir=lambda: tmp_path)
    for i, rate in enumerate((1e6, 2e6, 4e6)):  # the rods model's beds
        _record(tmp_path, "rods", f"tap-{i}", "tap", rate * 10, 10.0)
    _record(tmp_path, "spheres", "tap-0", "tap", 1e7, 10.0)  # the rods' tap-0 taken by another model: one run
    _record(tmp_path, "spheres", "tap-9", "tap", 9e7, 10.0)
    _record(tmp_path, "rods", "heap-0", "repose", 5e7, 10.0)
    _record(tmp_path, "rods", "heap-1", "repose", 5e7, 10.0)
    _record(tmp_path, "rods", "heap-2", "repose", 5e7, 10.0, status="crashed")  # did no whole work: not a speed
    own = speed_history(case, "rods")
    assert sorted(own["tap"][0]) == [1e6, 2e6, 4e6] and own["tap"][1] == "of the model"
    assert "repose" not in own  # two heaps that ran through, not three: not yet
    # two runs of its own: the case's, each run once (tap-0 is one run in two folders)
    assert speed_history(case, "spheres")["tap"] == ([1e6, 2e6, 4e6, 9e6], "of the case")
    # a hindcast leaves a run out: the rods have two of their own left, so the case's three others
    assert speed_history(case, "rods", skip="tap-2")["tap"] == ([1e6, 2e6, 9e6], "of the case")
    p = Probe(particle_steps_per_s=8e6, startup_s=0.5, particles=0, steps=0, wall_time_s=0, measured="")
    r = _rendered(experiment="tap", protocol={"taps": 2})
    r.setup.stage_caps = [500, 50, 50]
    at_probe, at_own = forecast(r, {}, p), forecast(r, {}, p, own)
    assert at_own.steps == at_probe.steps  # the speed moves the seconds only
    assert at_own.wall_s - 0.5 == pytest.approx(4 * (at_probe.wall_s - 0.5))  # the median, 2e6, a quarter of 8e6
    assert "2e+06/s, 3 runs of the model" in at_own.basis
    assert forecast(r, {}, None, own).wall_s is None  # no probe, no start-up time: still no seconds


def test_work_history_leaves_the_spheres_of_a_rod_out_of_its_ratio(tmp_path):
    # a repose run of 1,000 rods of two spheres that did twice the particle-steps of 1,000
    # spheres settled as fast as they did: its ratio is theirs
    case = SimpleNamespace(results_dir=lambda: tmp_path)
    prior = 1000 * prior_steps("repose", ["heap"], 100, [500], 1e-4, GEOMETRY)
    for model, spheres in (("spheres", 1), ("rods", 2)):
        _record(tmp_path, model, f"heap-{model}", "repose", 0.5 * prior * spheres, 10.0)
        meta = {"experiment": "repose", "protocol": {}, "estimated_particles": 1000, "chunk_steps": 100,
                "max_chunks": 500, "dt": 1e-4, "geometry": GEOMETRY,
                "classes": [{"mass_fraction": 1.0, "diameter_m": 1e-3, "spheres": spheres}]}
        (tmp_path / "dem" / model / "quick" / "runs" / f"heap-{model}" / "meta.json").write_text(json.dumps(meta))
    assert work_history(case)["repose"] == pytest.approx([0.5, 0.5])


def test_work_and_chunks_are_read_from_liggghts_own_lines():
    out = ("Loop time of 0.5 on 1 procs for 1 steps with 100 atoms\n"
           "PACKCLI chunk fill 201 1e-3 100 0\nLoop time of 1.5 on 1 procs for 200 steps with 100 atoms\n"
           "PACKCLI chunk fill 401 1e-6 90 0\nLoop time of 1.0 on 1 procs for 200 steps with 90 atoms\n"
           "PACKCLI chunk tap1 601 1e-7 90 0\nLoop time of nan on 1 procs for 200 steps with 90 atoms\n")
    assert work_done(out) == (401, 100 + 200 * 100 + 200 * 90, 3.0)  # an unreadable time is not counted
    assert stage_chunks(out) == {"fill": 2, "tap1": 1}


# ---------------------------------------------------------------- with the real binary
@pytest.mark.liggghts
def test_probe_is_a_real_run_and_cached(liggghts, probe_cache):
    first = probe()
    # LIGGGHTS on one core: millions of particle-steps per second, not thousands nor billions
    assert 1e5 < first.particle_steps_per_s < 1e9 and 0 <= first.startup_s < 30
    assert first.steps > 1000 and first.particles > 1000
    again = probe()
    assert again.cached and again.particle_steps_per_s == first.particle_steps_per_s
    cache = probe_cache / again.cache_file.rsplit("/", 1)[-1]
    cache.write_text("{not json")  # a garbled cache is measured again, not trusted
    fresh = probe()
    assert not fresh.cached and 1e5 < fresh.particle_steps_per_s < 1e9
    assert json.loads(cache.read_text())["particle_steps_per_s"] == fresh.particle_steps_per_s


@pytest.fixture(scope="module")
def priced(tmp_path_factory, liggghts):
    """A sweep of the test case's three tap runs, after a dry run of the same plan."""
    from click.testing import CliRunner
    from conftest import DEM_CASE

    case = tmp_path_factory.mktemp("cost") / "case"
    shutil.copytree(DEM_CASE, case)
    args = ["sweep", str(case), "--experiments", "tap", "--resolution", "quick", "--replicates", "1"]
    dry = CliRunner().invoke(main, [*args, "--dry-run"])
    dry_json = json.loads(CliRunner().invoke(main, [*args, "--dry-run", "--json"]).output)
    dry_listing = sorted((p.relative_to(case).as_posix() for p in case.rglob("*")))
    swept = CliRunner().invoke(main, [*args, "--jobs", "2", "--quiet"])
    return case, args, dry, dry_json, dry_listing, swept


@pytest.mark.liggghts
def test_dry_run_prices_every_run_and_writes_nothing(priced):
    from conftest import DEM_CASE

    case, _, dry, doc, listing, _ = priced
    assert dry.exit_code == 0, dry.output
    rows = [line for line in dry.output.splitlines() if line.startswith("tap-")]
    assert len(rows) == 3 and "3 runs, 3 to run" in dry.output and "particle-steps/s" in dry.output
    assert len(doc["runs"]) == 3 and doc["probe"]["particle_steps_per_s"] > 0
    for r in doc["runs"]:
        assert r["particles"] > 0 and 0 < r["steps"] <= r["steps_cap"] and 0 < r["wall_s"] <= r["wall_cap_s"]
    # three runs on one job: the sum of their forecasts
    assert doc["wall_time_forecast_s"] == pytest.approx(sum(r["wall_s"] for r in doc["runs"]))
    # nothing was added to the case: the same files as the case it was copied from
    assert listing == sorted(p.relative_to(DEM_CASE).as_posix() for p in DEM_CASE.rglob("*"))


@pytest.mark.liggghts
def test_manifest_holds_forecast_and_measured_side_by_side(priced):
    case, _, _, _, _, swept = priced
    assert swept.exit_code == 0, swept.output
    assert "forecast" in swept.output
    manifest = json.loads((case / "results" / "dem" / "baseline" / "quick" / "manifest.json").read_text())
    assert manifest["forecast_wall_s"] > 0 and manifest["wall_time_s"] > 0
    for r in manifest["runs"]:
        assert r["status"] == "finished" and r["wall_time_forecast_s"] > 0 and r["wall_time_s"] > 0
        assert r["steps"] <= r["steps_cap"] and r["particle_steps"] > 0
        # a sanity bound only (the +-30 % target is measured by benchmarks/forecast_check.py on an
        # idle machine): a busy machine must not fail this test
        assert 0.2 < r["wall_time_s"] / r["wall_time_forecast_s"] < 5, r
    st = json.loads((case / "results" / "dem" / "baseline" / "quick" / manifest["runs"][0]["folder"]
                     / "status.json").read_text())
    # LIGGGHTS' loop summaries against packcli's chunk lines: every step is an insertion step or a chunk
    meta = json.loads((case / "results" / "dem" / "baseline" / "quick" / manifest["runs"][0]["folder"]
                       / "meta.json").read_text())
    assert st["steps"] == 1 + sum(st["stage_chunks"].values()) * meta["chunk_steps"]


@pytest.mark.liggghts
def test_dry_run_after_the_sweep_knows_what_is_done_and_learns_from_it(priced, dem_case):
    from click.testing import CliRunner
    from packcli.case.loader import load_case

    case, args, _, _, _, _ = priced
    again = CliRunner().invoke(main, [*args, "--dry-run", "--json"])
    doc = json.loads(again.output)
    assert all(r["cached"] for r in doc["runs"]) and doc["wall_time_forecast_s"] == 0.0
    assert len(work_history(load_case(case))["tap"]) == 3
    more = CliRunner().invoke(main, [*args[:-1], "2", "--dry-run", "--json"])  # a second seed of each
    doc = json.loads(more.output)
    new = [r for r in doc["runs"] if not r["cached"]]
    assert len(new) == 3 and all("3 runs of the case" in r["basis"] for r in new)
    # and their seconds at the first sweep's own speed (the same model's three tap runs)
    assert all("/s, 3 runs of the model" in r["basis"] for r in new)



@pytest.mark.liggghts
def test_calibration_dry_run_adds_up_its_sweeps_and_writes_nothing(priced):
    from click.testing import CliRunner

    case, _, _, _, _, swept = priced
    assert swept.exit_code == 0, swept.output
    before_listing = sorted(p.relative_to(case).as_posix() for p in case.rglob("*"))
    args = ["calibrate", str(case), "--add", "cohesion", "--on", "repose_deg", "--bounds", "1e4,5e5",
            "--max-evals", "4", "--resolution", "quick", "--replicates", "1", "--dry-run"]
    text = CliRunner().invoke(main, args)
    assert text.exit_code == 0, text.output
    assert "calibration: up to 4 sweeps for the fit" in text.output
    doc = json.loads(CliRunner().invoke(main, [*args, "--json"]).output)
    assert sorted(p.relative_to(case).as_posix() for p in case.rglob("*")) == before_listing
    first, before, validation = doc["first"], doc["before"], doc["validation"]
    # the fit's first sweep: the one measured angle (0:1), at scipy's first point of the log-space bounds
    assert [(r["experiment"], r["mixture"]) for r in first["runs"]] == [("repose", "0:1")]
    assert doc["first_values"]["cohesion.cohesion_energy_density"] == pytest.approx(
        10 ** (4 + 0.5 * (3 - 5**0.5) * math.log10(50)))
    # the model itself on every measured point: the sweep's three tap runs are done, priced at nothing
    assert sorted(r["cached"] for r in before["runs"]) == [False, True, True, True]
    assert len(validation["runs"]) == 3
    assert all(not r["cached"] and r["experiment"] == "tap" for r in validation["runs"])
    assert doc["evaluation_forecast_s"] == pytest.approx(first["runs"][0]["wall_s"])
    assert doc["wall_time_forecast_s"] == pytest.approx(first["wall_time_forecast_s"] + 3 * doc["evaluation_forecast_s"]
                                                        + before["wall_time_forecast_s"]
                                                        + validation["wall_time_forecast_s"])

def test_dry_run_without_liggghts_still_counts(tmp_path, monkeypatch):
    from click.testing import CliRunner
    from conftest import DEM_CASE

    monkeypatch.setenv("PACKCLI_LIGGGHTS", str(tmp_path / "no-such-liggghts"))
    res = CliRunner().invoke(main, ["sweep", str(DEM_CASE), "--experiments", "fill", "--resolution", "quick",
                                    "--dry-run"])
    assert res.exit_code == 0, res.output
    assert "no wall-time forecast" in res.output and "not found" in res.output
    assert len([line for line in res.output.splitlines() if line.startswith("fill-")]) == 3


def test_dry_run_says_where_sizes_lie_further_apart_than_any_forecast_was_checked_on(tmp_path, monkeypatch):
    """A plan with spheres 12.5x apart in size (8 and 100 um) is priced, and told to be unchecked:
    the neighbour lists of such beds cost what the equal-sphere probe never sees (docs/dem.md);
    the test case's own spread (1.9x) gets no such line."""
    from click.testing import CliRunner
    from conftest import DEM_CASE

    monkeypatch.setenv("PACKCLI_LIGGGHTS", str(tmp_path / "no-such-liggghts"))  # counting needs no binary
    case = tmp_path / "case"
    shutil.copytree(DEM_CASE, case)
    toml = case / "case.toml"
    text = toml.read_text().replace("diameter_um = 40.0", "diameter_um = 8.0").replace("diameter_um = 75.0",
                                                                                        "diameter_um = 100.0")
    toml.write_text(text.replace('"0:1" = [0, 1]', '"0:1" = [0, 1]\n"1:99" = [1, 99]'))
    args = ["sweep", str(case), "--experiments", "fill", "--resolution", "quick", "--replicates", "1", "--dry-run"]
    wide = CliRunner().invoke(main, [*args, "--mixtures", "1:99,0:1"])
    assert wide.exit_code == 0, wide.output
    note = [line for line in wide.output.splitlines() if line.startswith("forecast unchecked")]
    assert len(note) == 1 and "1 run(s) with spheres up to 12.5x apart" in note[0], wide.output
    doc = json.loads(CliRunner().invoke(main, [*args, "--mixtures", "1:99", "--json"]).output)
    assert doc["size_spread"].startswith("forecast unchecked")
    narrow = CliRunner().invoke(main, ["sweep", str(DEM_CASE), "--experiments", "fill", "--resolution", "quick",
                                       "--replicates", "1", "--dry-run", "--json"])
    assert json.loads(narrow.output)["size_spread"] is None


def test_dry_run_refuses_a_run_past_max_particles(tmp_path, runner):
    from conftest import DEM_CASE, one_line_error

    case = tmp_path / "case"
    shutil.copytree(DEM_CASE, case)
    toml = case / "case.toml"
    toml.write_text(toml.read_text().replace("max_settle_time_s = 1.0", "max_settle_time_s = 1.0\nmax_particles = 100"))
    res = runner.invoke(main, ["sweep", str(case), "--experiments", "tap", "--resolution", "quick", "--dry-run"])
    line = one_line_error(res.exit_code, res.stderr)
    assert "dem.max_particles = 100" in line and "case.toml" in line and "coarser resolution" in line
    assert int(re.search(r"needs ~(\d+) particles", line).group(1)) > 100  # the run's own count
    assert not (case / "results").exists()


def test_a_pool_starts_the_dearest_runs_first():
    from packcli.dem.sweep import largest_first

    def run(run_id, particles):
        return SimpleNamespace(run_id=run_id, setup=SimpleNamespace(estimated_particles=particles))

    def price(wall):
        return SimpleNamespace(wall_s=wall, particles=1, spheres=1, steps=1)

    runs = [run("a", 10), run("b", 1000), run("c", 100)]
    assert [r.run_id for r in largest_first(runs, {"a": price(5.0), "b": price(1.0), "c": price(9.0)})] == ["c", "a", "b"]
    assert [r.run_id for r in largest_first(runs, {})] == ["b", "c", "a"]  # no forecast: by particles


@pytest.mark.liggghts
def test_diagnose_dry_run_prices_the_model_and_every_probe_and_writes_nothing(priced):
    from collections import Counter

    from click.testing import CliRunner

    case = priced[0]
    before = sorted(p.relative_to(case).as_posix() for p in case.rglob("*"))
    args = ["diagnose", str(case), "--candidates", "cohesion,adhesion_eepa", "--resolution", "quick",
            "--replicates", "1", "--dry-run"]
    doc = json.loads(CliRunner().invoke(main, [*args, "--json"]).output)
    # the model and its probes (EEPA at its probe and at zero adhesion: switching it on changes the
    # contact model), each on the case's measured points: three tap beds and the 0:1 heap
    assert Counter(r["model"] for r in doc["runs"]) == {
        "baseline": 4, "baseline+cohesion": 4, "baseline+adhesion_eepa": 4, "baseline+adhesion_eepa-zero": 4}
    # the sweep before ran the model's three tap beds: the diagnosis takes them, prices the rest
    assert {(r["model"], r["experiment"]) for r in doc["runs"] if r["cached"]} == {("baseline", "tap")}
    new = [r for r in doc["runs"] if not r["cached"]]
    assert len(new) == 13 and all(0 < r["wall_s"] <= r["wall_cap_s"] for r in new)
    assert doc["wall_time_forecast_s"] == pytest.approx(sum(r["wall_s"] for r in new))  # one job: the sum
    text = CliRunner().invoke(main, args)
    assert text.exit_code == 0 and "16 runs, 13 to run (3 done)" in text.output and "the first queue only" in text.output
    assert before == sorted(p.relative_to(case).as_posix() for p in case.rglob("*"))  # nothing written
    bad = CliRunner().invoke(main, [*args[:3], "kohesion", *args[4:]])
    assert bad.exit_code == 2 and "--candidates" in bad.output and "Traceback" not in bad.output
