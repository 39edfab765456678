"""Real LIGGGHTS runs on the small DEM case: physics, not numbers fixed from one run."""

import os
import shutil
import time

import pytest

pytestmark = pytest.mark.liggghts


@pytest.mark.parametrize("mixture", ["1:0", "1:1", "0:1"])
def test_tap_run_finishes_with_plausible_packing(dem_runs, mixture):
    r, st = dem_runs("tap", mixture)
    assert st.status == "finished", (st.failure, st.message, st.log_tail[-5:])
    res = st.result
    # random packings of frictional spheres in a narrow cylinder: between loose and close random
    assert 0.5 < res["bulk_pf"] < 0.75
    assert 0.5 < res["tap_pf"] < 0.75
    # a mixture conserves what was inserted: every particle is still in the container
    assert res["particles"] == pytest.approx(r.setup.estimated_particles, rel=0.25)
    assert len(res["compaction_curve"]) == 3
    assert res["hausner_ratio"] == pytest.approx(res["tap_pf"] / res["bulk_pf"])


def test_tapping_does_not_loosen(dem_runs):
    # tapping compacts: tap PF >= bulk PF (allowing the noise of a bed of a few hundred spheres)
    for mixture in ("1:0", "0:1", "1:1"):
        _, st = dem_runs("tap", mixture)
        assert st.result["tap_pf"] >= st.result["bulk_pf"] - 0.005, mixture


def test_bimodal_mix_packs_denser_than_monosized(dem_runs):
    mono = max(dem_runs("tap", "1:0")[1].result["tap_pf"], dem_runs("tap", "0:1")[1].result["tap_pf"])
    assert dem_runs("tap", "1:1")[1].result["tap_pf"] > mono - 0.01


def test_cohesive_powder_packs_looser(dem_runs):
    _, plain = dem_runs("fill", "0:1")
    _, sticky = dem_runs("fill", "0:1", effects={"cohesion": {"cohesion_energy_density": 1e5}}, max_settle_time_s=1.0)
    assert plain.ok and sticky.ok, (plain.message, sticky.message)
    assert sticky.result["bulk_pf"] < plain.result["bulk_pf"] - 0.01
    # and the cohesion is in the deck's model line only when switched on
    deck_plain = (dem_runs.base / plain.run_id / "in.deck").read_text()
    deck_sticky = (dem_runs.base / sticky.run_id / "in.deck").read_text()
    assert "cohesion sjkr" not in deck_plain and "cohesion sjkr" in deck_sticky
    assert "cohesionEnergyDensity" in deck_sticky and "cohesionEnergyDensity" not in deck_plain


def test_a_poured_bed_loosens_as_the_particles_friction_rises(dem_runs):
    # frictional spheres jam looser the more they resist sliding: ~0.64 at zero friction toward
    # ~0.55 at high friction, most of the fall below 0.5 (Silbert 2010; packing-notes); the walls
    # keep the case's 0.5. Measured: 0.561 at 0.05, 0.515 at 0.5, 0.501 at 1.0; one bed's SD over
    # seeds is 0.0074 (below), so 0.5 -> 1.0 is asserted only not to pack denser
    runs = dem_runs.many([("fill", "0:1", dict(effects={"particle_friction": {"coefficient": c}}))
                          for c in (0.05, 1.0)])
    (_, smooth), (_, rough) = runs
    _, base = dem_runs("fill", "0:1")  # the case's friction 0.5
    for st in (smooth, rough, base):
        assert st.ok, (st.failure, st.message)
    assert smooth.result["bulk_pf"] > base.result["bulk_pf"] + 0.02
    assert rough.result["bulk_pf"] < base.result["bulk_pf"] + 0.01
    assert 0.5 < rough.result["bulk_pf"] and smooth.result["bulk_pf"] < 0.66  # between loose and close
    deck = (dem_runs.base / smooth.run_id / "in.deck").read_text()
    assert "coefficientFriction peratomtypepair" in deck


def test_repose_angle_rises_with_rolling_friction(dem_runs):
    # the particles' rolling friction alone: the walls and the plate (part of the walls here) keep
    # the case's 0.1 (measured: 9.9 deg at 0.3, 16.7 deg at 0.6)
    (_, low), (_, high) = dem_runs.many([("repose", "0:1", dict(effects={"rolling_resistance": {"coefficient": c}}))
                                         for c in (0.3, 0.6)])
    assert low.ok and high.ok, (low.failure, low.message, high.failure, high.message)
    assert 3 < low.result["repose_deg"] < high.result["repose_deg"] < 60
    assert high.result["passed_fraction"] > 0.9


def test_the_funnel_empties_at_beverloos_rate_and_more_slowly_as_rolling_friction_rises(dem_runs, dem_case):
    # the runs of the test above. Beverloo's law W = C rho_b sqrt(g) (D - k d)^(5/2), C = 0.58 and
    # k = 1.4 for free-flowing grains (Beverloo et al. 1961): on the solid's density (the flow
    # coefficient, analysis/discharge.py) that is C x the bulk PF, 0.58 x 0.6 = 0.35 at a loose
    # packing. Measured: 0.31 at rolling 0.3, 0.26 at 0.6; the test holds it within a factor of
    # two of 0.35, computed here from the rate, and the rolling's dissipation slowing the flow
    import math

    from packcli.constants import GRAVITY

    runs = dem_runs.many([("repose", "0:1", dict(effects={"rolling_resistance": {"coefficient": c}}))
                          for c in (0.3, 0.6)])
    (_, low), (_, high) = runs
    assert low.ok and high.ok, (low.failure, low.message, high.failure, high.message)
    for rendered, st in runs:
        g, d = rendered.meta["geometry"], rendered.meta["classes"][0]["diameter_m"]
        free_orifice = g["orifice_diameter_m"] - 1.4 * d
        c = st.result["discharge_kg_s"] / (dem_case.true_density * 1e3 * math.sqrt(GRAVITY) * free_orifice**2.5)
        assert 0.5 * 0.58 * 0.6 < c < 2 * 0.58 * 0.6, st.result
        assert st.result["flow_coefficient"] == pytest.approx(c, rel=1e-6)
    assert high.result["discharge_s"] > 1.1 * low.result["discharge_s"]  # measured: 0.060 s -> 0.071 s


def test_the_walls_rolling_friction_is_an_effect_of_its_own_that_holds_the_heap(dem_runs):
    # the same particles on a plate that resists rolling as much as they do stand steeper
    # (measured: 9.9 deg on walls of 0.1, 26 deg on walls of 0.3): what the old rolling probe,
    # which set both, mostly measured (issue #14)
    _, particles = dem_runs("repose", "0:1", effects={"rolling_resistance": {"coefficient": 0.3}})
    _, both = dem_runs("repose", "0:1", effects={"rolling_resistance": {"coefficient": 0.3},
                                                 "wall_rolling_resistance": {"coefficient": 0.3}})
    assert particles.ok and both.ok, (both.failure, both.message)
    assert both.result["repose_deg"] > particles.result["repose_deg"] + 5


@pytest.mark.parametrize("walls", [0.0, 0.1])
def test_spheres_without_rolling_resistance_hold_no_heap(dem_runs, walls):
    # measured: the few spheres left keep rolling about the plate (not settled: walls 0) or lie
    # in a layer one or two spheres high (no heap: walls 0.1, a fitted "angle" of 0.00 deg);
    # either way the run gives no angle
    _, st = dem_runs("repose", "0:1", effects={"rolling_resistance": {"coefficient": 0.0},
                                               "wall_rolling_resistance": {"coefficient": walls}})
    assert (st.status, st.failure) in (("not_settled", None), ("failed", "no_heap"))
    assert not st.ok and not any(k.startswith("repose") for k in st.result), st.result


def test_same_run_is_cached(dem_runs, dem_case):
    from packcli.dem.experiments import read_results
    from packcli.dem.runner import execute

    r, st = dem_runs("tap", "0:1")
    again = execute(r, dem_runs.base, read_results=read_results)
    assert again.cached and again.result["tap_pf"] == st.result["tap_pf"]


def test_timestep_is_checked_in_the_deck(dem_runs):
    r, st = dem_runs("tap", "1:1")
    deck = (dem_runs.base / st.run_id / "in.deck").read_text()
    assert "check/timestep/gran" in deck
    assert r.setup.timestep["fraction_of_rayleigh"] == pytest.approx(0.2)
    # no LIGGGHTS warning that the step is too large
    out = (dem_runs.base / st.run_id / "stdout.txt").read_text()
    warnings = [l for l in out.splitlines() if l.startswith("WARNING") and "time" in l.lower() and "step" in l.lower()]
    assert warnings == []
    # hertz/history (+ rolling cdt) is on the compiled fast path: no whitelist warning
    assert st.whitelist_warnings == []


# ---------------------------------------------------------------- failure classes, provoked for real
def _render(dem_case, experiment="fill", mixture="0:1", **settings):
    import dataclasses

    from packcli.dem.profile import Profile
    from packcli.dem.render import render
    from packcli.dem.setup import build_setup

    s = dataclasses.replace(dem_case.dem, **settings) if settings else dem_case.dem
    return render(build_setup(dem_case, mixture, experiment, resolution="quick", settings=s),
                  Profile.from_env().version())


def test_missing_binary_is_recorded(tmp_path, monkeypatch, dem_case, liggghts):
    from packcli.dem.runner import execute

    r = _render(dem_case)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    st = execute(r, tmp_path)
    assert st.status == "failed" and st.failure == "binary_missing"
    assert "not found" in st.message
    assert (tmp_path / r.run_id / "status.json").exists()


def test_lost_atoms(tmp_path, dem_case, liggghts):
    from packcli.dem.runner import execute

    r = _render(dem_case)
    deck = r.files["in.deck"].decode()
    # take the floor away: the poured particles fall out of the box
    r.files["in.deck"] = "\n".join(l for l in deck.splitlines() if not l.startswith("fix wall_floor")).encode()
    st = execute(r, tmp_path)
    assert st.failure == "lost_atoms", (st.failure, st.message)
    assert st.result == {}


def test_error_line_is_a_crash(tmp_path, dem_case, liggghts):
    from packcli.dem.runner import execute

    r = _render(dem_case)
    # a model LIGGGHTS does not know: the deck passes packcli's command check, LIGGGHTS stops with ERROR
    r.files["in.deck"] = r.files["in.deck"].replace(b"pair_style gran model hertz", b"pair_style gran model nonsense")
    assert b"model nonsense" in r.files["in.deck"]
    st = execute(r, tmp_path)
    assert st.failure == "crashed" and st.message.startswith("ERROR")


def test_a_cached_run_read_by_another_analysis_is_read_again_not_rerun(tmp_path, dem_case, liggghts):
    """The run id is the deck's digest, not the analysis's: a run cached by a packcli whose
    analysis gave other numbers is read again from its dumps (experiments.ANALYSIS_VERSION), and
    LIGGGHTS is not started again."""
    import json

    from packcli.dem.experiments import read_results
    from packcli.dem.runner import execute

    r = _render(dem_case)
    st = execute(r, tmp_path, read_results=read_results, timeout_s=600)
    assert st.ok and st.analysis_version == read_results.version
    status, stdout = tmp_path / r.run_id / "status.json", tmp_path / r.run_id / "stdout.txt"
    ran = stdout.stat().st_mtime_ns
    # as an older analysis left it: another number, no version
    old = json.loads(status.read_text())
    read_now = old["result"]["bulk_pf"]
    old["result"]["bulk_pf"], old["analysis_version"] = 0.99, None
    status.write_text(json.dumps(old))
    again = execute(r, tmp_path, read_results=read_results)
    assert again.cached and again.result["bulk_pf"] == read_now
    recorded = json.loads(status.read_text())
    assert recorded["result"]["bulk_pf"] == read_now and recorded["analysis_version"] == read_results.version
    assert json.loads((tmp_path / r.run_id / "result.json").read_text())["bulk_pf"] == read_now
    assert stdout.stat().st_mtime_ns == ran  # read, not run
    # read by this analysis: taken as recorded, not read a third time
    recorded["result"]["bulk_pf"] = 0.5
    status.write_text(json.dumps(recorded))
    assert execute(r, tmp_path, read_results=read_results).result["bulk_pf"] == 0.5


def test_timeout_kills_the_process_group(tmp_path, dem_case, liggghts):
    from packcli.dem.runner import execute

    r = _render(dem_case, "tap", "1:1")
    t0 = time.monotonic()
    st = execute(r, tmp_path, timeout_s=1.0)
    assert st.failure == "timeout"
    assert time.monotonic() - t0 < 15
    # no process is left working in the run's folder
    time.sleep(0.3)
    left = []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                cwd = os.readlink(f"/proc/{pid}/cwd")
            except OSError:
                continue
            if r.run_id in cwd:
                left.append(pid)
    assert left == []


def test_not_settled_is_a_result_state(tmp_path, dem_case, liggghts):
    from packcli.dem.experiments import read_results
    from packcli.dem.runner import execute

    r = _render(dem_case, settle_ke_ratio=1e-12, max_settle_time_s=1e-3)
    st = execute(r, tmp_path, read_results=read_results)
    assert st.status == "not_settled" and st.result == {}
    assert "fill" in st.stages_not_settled


def test_truncated_dump_gives_no_number(tmp_path, dem_runs):
    from packcli.dem.experiments import read_results
    from packcli.dem.runner import RunStatus, collect

    r, st = dem_runs("fill", "0:1")
    src = dem_runs.base / st.run_id
    dst = tmp_path / "run"
    shutil.copytree(src, dst)
    dump = (dst / "fill.dump").read_text().splitlines()
    (dst / "fill.dump").write_text("\n".join(dump[: len(dump) // 2]) + "\n")
    out = collect(RunStatus(st.run_id, "finished"), dst, r.meta, read_results)
    assert out.status == "failed" and out.failure == "truncated_dump" and out.result == {}


def test_partial_folder_is_never_taken_as_finished(tmp_path, dem_case, liggghts):
    from packcli.dem.runner import execute, load_status

    r = _render(dem_case)
    # a sweep killed mid-run leaves a .partial folder and no final folder
    (tmp_path / f".{r.run_id}.partial").mkdir()
    (tmp_path / f".{r.run_id}.partial" / "stdout.txt").write_text("half")
    assert load_status(tmp_path / r.run_id) is None
    st = execute(r, tmp_path)
    assert st.ok and not st.cached
    assert not (tmp_path / f".{r.run_id}.partial").exists()


def test_cohesive_powder_arches_over_a_narrow_orifice(tmp_path, dem_case, liggghts):
    # measured: SJKR cohesion 3e5 J/m3 with a 4-diameter orifice holds ~98 % of the powder in the
    # funnel; the run is recorded as no flow with the fraction that passed, and gives no angle. The
    # arch jiggles (its kinetic energy grows, the gate never closes): the deck ends it once the pour's
    # expected time has passed with too little through to reach the no-flow threshold by the cap
    # (measured: 254 of 762 chunks, a third of the time the cap took)
    import dataclasses

    from packcli.dem.experiments import read_results
    from packcli.dem.profile import Profile
    from packcli.dem.render import render
    from packcli.dem.runner import execute
    from packcli.dem.setup import build_setup

    from packcli.effects import EFFECTS

    s = dem_case.dem
    for name in ("cohesion", "wall_adhesion"):
        s = EFFECTS[name].apply(s, {"cohesion_energy_density": 3e5})
    s = dataclasses.replace(s, repose={**dem_case.dem.repose, "orifice_diameters": 4.0})
    r = render(build_setup(dem_case, "0:1", "repose", resolution="quick", settings=s), Profile.from_env().version())
    st = execute(r, tmp_path, read_results=read_results, timeout_s=600)
    assert st.failure == "no_flow", (st.status, st.failure, st.message)
    assert st.result["passed_fraction"] < 0.5 and "repose_deg" not in st.result
    assert st.stage_chunks["heap"] < r.meta["max_chunks"] / 2  # stopped as arched, long before the cap


def test_side_walls_loosen_the_packing(dem_runs):
    # the same powder in a side-periodic cell (no walls) packs denser than in the cylinder of the
    # same width: the wall effect, which a real cylinder hundreds of particles wide hardly has
    _, walled = dem_runs("tap", "0:1")
    _, open_ = dem_runs("tap", "0:1", container="periodic")
    assert open_.ok, open_.message
    assert open_.result["bulk_pf"] > walled.result["bulk_pf"] + 0.02
    assert 0.5 < open_.result["bulk_pf"] < 0.66  # loose-to-close random packing of frictional spheres


def test_version_probe_leaves_no_file_behind(tmp_path, monkeypatch, liggghts):
    # measured: `liggghts -h` writes log.liggghts into the working directory (it did, into a case folder)
    from packcli.dem.profile import Profile, _version

    monkeypatch.chdir(tmp_path)
    _version.cache_clear()
    assert Profile.from_env().version().startswith("LIGGGHTS")
    assert list(tmp_path.iterdir()) == []


def test_one_beds_own_error_is_the_scatter_between_seeds(dem_runs):
    """The within-run error a prediction carries with one replicate (issue #14): a bed's spread
    over its four quadrant columns (analysis/packing.py) must estimate how far another seed's bed
    lands. Measured on the test case's 0:1 beds (8 seeds): SD over seeds 0.0074 (poured) and
    0.0070 (tapped), rms within-run SE 0.0068 and 0.0075; slabs in height gave 2x too much."""
    import numpy as np

    runs = [st for _, st in dem_runs.many([("tap", "0:1", dict(seed=s)) for s in range(1, 9)])]
    assert all(st.ok for st in runs)
    from packcli.dem.experiments import experiment

    own = [experiment("tap").within_run_se(st.result) for st in runs]
    # the plateau (tap_pf) too: its error is the last bed's with the compaction fit's added
    for value in ("bulk_pf", "tap_pf_last", "tap_pf"):
        spread = np.std([st.result[value] for st in runs], ddof=1)
        within = np.sqrt(np.mean([o[value] ** 2 for o in own]))
        assert 0.5 < within / spread < 2.0, (value, spread, within)


def test_one_heaps_sector_scatter_is_about_the_scatter_between_seeds(dem_runs):
    """A heap's own error is the SE over its fitted sectors or, where larger, their line fits'
    (analysis/repose.py). Measured on the test case's 0:1 heap (particle rolling 0.6, 8 seeds):
    SD over seeds 3.3 deg, rms sector SE 4.8 deg: it errs wide, not narrow."""
    import numpy as np

    heaps = [st for _, st in dem_runs.many([("repose", "0:1", dict(seed=s, effects={"rolling_resistance": {
        "coefficient": 0.6}})) for s in range(1, 9)])]
    ok = [st.result for st in heaps if st.ok]
    assert len(ok) >= 6
    spread = np.std([r["repose_deg"] for r in ok], ddof=1)
    within = np.sqrt(np.mean([r["repose_sem"] ** 2 for r in ok]))
    assert 0.6 < within / spread < 3.0, (spread, within)
