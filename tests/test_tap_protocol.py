"""The tap protocol from case to deck (stroke, schedule, caps) and, with LIGGGHTS, what it does to
a bed: compaction to a plateau, the plateau from the law, segregation."""

import dataclasses
import math
import re

import numpy as np
import pytest

from packcli.constants import GRAVITY
from packcli.dem.render import render
from packcli.dem.setup import build_setup


def _tap(case, scale=None, **settings):
    s = dataclasses.replace(case.dem, **settings)
    if scale is not None:
        s = dataclasses.replace(s, size_scale=scale)
    return build_setup(case, "1:1", "tap", resolution="quick", settings=s)


def test_the_stroke_keeps_its_ratio_to_the_finest_particles_at_any_size_scale(dem_case):
    # Froude similarity: the impact v^2 / (g d) = 2 h / d is what the particles feel; simulating them
    # 10x or 20x larger must not make the tap gentler. The default counts the stroke in the finest
    # powder's D50: the test case's 1:1 is 0.4 mm and 0.75 mm spheres at size_scale 10 (case.toml)
    a, b = _tap(dem_case, 10.0), _tap(dem_case, 20.0)
    for s, scale in ((a, 10.0), (b, 20.0)):
        fine = 0.04e-3 * scale
        assert s.protocol["tap_height_m"] == pytest.approx(0.5 * fine)  # the default: half the finest D50
        assert s.protocol["stroke_fine_diameters"] == pytest.approx(0.5)
        assert s.protocol["stroke_diameters"] == pytest.approx(0.5 * 0.04 / 0.075)  # in the coarse D50
        assert s.protocol["tap_impact_velocity"] == pytest.approx(math.sqrt(2 * GRAVITY * 0.5 * fine))
    froude = [s.protocol["tap_impact_velocity"] ** 2 / (GRAVITY * 0.04e-3 * k) for s, k in ((a, 10.0), (b, 20.0))]
    assert froude[0] == pytest.approx(froude[1]) == pytest.approx(1.0)
    assert b.protocol["tap_height_m"] == pytest.approx(2 * a.protocol["tap_height_m"])


def test_a_stroke_in_apparatus_lengths_counts_in_the_largest_d50(dem_case):
    s = _tap(dem_case, 10.0, tap_stroke_diameters=0.4)
    assert s.protocol["tap_height_m"] == pytest.approx(0.4 * 0.075e-3 * 10)
    assert "0.4 apparatus lengths" in s.protocol["stroke_basis"]


def test_a_real_stroke_is_simulated_size_scale_times_larger(dem_case):
    s = _tap(dem_case, 10.0, tap_height_mm=3.0)
    assert s.protocol["tap_height_m"] == pytest.approx(3e-3 * 10)
    # the lab's 3 mm is 40 of the 75 um particles: 40 apparatus lengths here too
    assert s.protocol["stroke_diameters"] == pytest.approx(3.0 / 0.075)
    assert "3 mm real x size_scale" in s.protocol["stroke_basis"]


def test_the_deck_dumps_and_tests_on_the_schedule(dem_case):
    s = _tap(dem_case, taps=45, plateau_window=10)
    p = s.protocol
    assert p["dump_taps"] == list(range(1, 11)) + [15, 20, 25, 30, 35, 40, 45]
    assert p["check_taps"] == [30, 40]  # from the third window: the curve's start is there to fit
    deck = render(s, "3.8.0").files["in.deck"].decode()
    assert deck.count("write_dump all custom taps.dump") == len(p["dump_taps"])
    assert len(re.findall(r'^if ".*" then "variable stop_tap equal (\d+)" "jump SELF taps_done"$', deck, re.M)) == 2
    # each tap within its own cap, far below the pour's
    caps = re.findall(r"^variable n_(\w+) loop (\d+)$", deck, re.M)
    assert caps[0][0] == "fill" and int(caps[0][1]) == s.max_chunks
    assert {int(c) for n, c in caps[1:]} == {s.stage_caps[1]} and s.stage_caps[1] < s.max_chunks


def test_every_tap_the_rule_is_tested_on_is_dumped_whatever_the_window(dem_case):
    from packcli.dem.run_folder import check_meta
    from packcli.errors import InputError

    s = _tap(dem_case, taps=50, plateau_window=7)
    assert s.protocol["check_taps"] == [21, 28, 35, 42, 49]
    assert set(s.protocol["check_taps"]) <= set(s.protocol["dump_taps"]) and s.protocol["dump_taps"][-1] == 50
    meta = render(s, "3.8.0").meta
    check_meta(meta, "meta.json")  # what packcli renders, packcli reads back
    meta["protocol"]["dump_taps"] = []
    with pytest.raises(InputError, match="protocol.dump_taps"):
        check_meta(meta, "meta.json")


def test_the_worst_case_counts_each_stage_at_its_own_cap(dem_case):
    s = _tap(dem_case, taps=45)
    assert len(s.stage_caps) == 46 and s.stage_caps[0] == s.max_chunks
    # a tap's cap: the flight of a particle thrown up at the impact speed plus 50 chunks
    chunk = s.chunk_steps * s.dt
    flight = 2 * s.protocol["tap_impact_velocity"] / GRAVITY
    assert s.stage_caps[1] == min(s.max_chunks, math.ceil((flight + 25 * math.sqrt(s.d_max / GRAVITY)) / chunk))


# ---------------------------------------------------------------- with LIGGGHTS
# the test case in the side-periodic cell, every mixture in the same apparatus (the coarse D50):
# the default stroke (half the fine D50: 0.27 coarse D50) and plateau rule, at most 100 taps (the
# one-size bed levels off after 80-90 at this stroke, the 1:1 after 60)
TAPPED = dict(container="periodic", apparatus="case", taps=100)
MIXED = {**TAPPED, "taps": 40}  # 40 taps: Hausner 1.08 there already


@pytest.fixture(scope="module")
def tapped(dem_runs):
    """The one-size and the 1:1 bed tapped, the two long runs side by side on the two cores."""
    (_, one_size), (_, mixed) = dem_runs.many([("tap", "0:1", TAPPED), ("tap", "1:1", MIXED)])
    return {"0:1": one_size, "1:1": mixed}


@pytest.mark.liggghts
def test_one_size_bed_compacts_to_a_plateau_and_cannot_segregate(tapped):
    st = tapped["0:1"]
    assert st.ok, st.message
    r = st.result
    curve = np.array(r["compaction_curve"])
    # compaction: the bed after its last tap is denser than poured by more than its tap-to-tap scatter
    assert r["tap_pf_last"] > r["bulk_pf"] + 0.02
    # monotone within the noise: no window of five dumped taps below the one before it by more than a point
    means = [curve[i:i + 5].mean() for i in range(0, len(curve) - 4, 5)]
    assert all(b > a - 0.01 for a, b in zip(means, means[1:])), means
    # the plateau: reached before the cap or at it by the rule, and the law's plateau not below
    # where the bed ended (within the scatter of its last points)
    assert r["plateau_reached"] and r["taps"] <= 100
    fit = r["compaction_fit"]
    assert r["tap_pf_basis"] == "plateau of the compaction law" and r["tap_pf"] == fit["asymptote"]
    assert r["tap_pf"] >= r["tap_pf_last"] - 2 * max(fit["rms"], 1e-3)
    assert r["hausner_ratio"] == pytest.approx(r["tap_pf"] / r["bulk_pf"])
    # the plateau's error, as a prediction carries it, is at least the last bed's own sampling
    # error: the fit's SE alone is of the curve, not of the bed (measured on the paper case's
    # 0:8 bed: fit SEs 0.001, SD over seeds 0.017; docs/results/paper-l-bed-seeds.csv)
    from packcli.dem.experiments import experiment

    own = experiment("tap").within_run_se(r)
    assert own["tap_pf"] >= r["tap_pf_last_sem"] > 0 and own["tap_pf"] >= r["tap_pf_se"]
    # the Hausner ratio's own error is its columns' (four, as the PFs'), with the plateau fit's
    assert len(r["bulk_pf_columns"]) == len(r["tap_pf_last_columns"]) == 4
    assert own["hausner_ratio"] == r["hausner_ratio_se"] >= r["hausner_ratio"] * r["tap_pf_se"] / r["tap_pf"] > 0
    # one size: nothing to segregate
    assert r["segregation"] == 0.0 and r["bulk_segregation"] == 0.0 and set(r["segregation_curve"]) == {0.0}
    # but one size can order: tapped, its interior (one layer of ~50 spheres here, two diameters
    # clear of floor and top) turns crystal-like, from none poured (measured: 8 % after 25 taps,
    # 26 % where the rule stopped it; the larger 1:0 bed 0.2 % after 60 taps, 35 % after 500:
    # benchmarks/long_taps.py), which the mixture below cannot
    assert 0.05 < r["crystalline"] <= 1.0
    # and a sweep says so in one line (the mixture's bed below gives none)
    from packcli.dem.sweep import order_summary

    assert order_summary([st]).startswith("ordered: 1 tapped bed(s)")


def test_the_ordered_beds_line_counts_only_finished_beds_over_the_threshold():
    from packcli.dem.runner import RunStatus
    from packcli.dem.sweep import order_summary

    runs = [RunStatus("a", "finished", result={"crystalline": 0.35}), RunStatus("b", "finished", result={"crystalline": 0.02}),
            RunStatus("c", "finished", result={"crystalline": None}), RunStatus("d", "finished", result={"repose_deg": 30.0}),
            RunStatus("e", "failed", result={"crystalline": 0.9})]
    line = order_summary(runs)
    assert line.startswith("ordered: 1 tapped bed(s)") and "up to 35 %" in line
    assert order_summary(runs[1:4]) is None and order_summary([]) is None


def test_a_hausner_ratio_whose_columns_all_compact_alike_has_no_sampling_error():
    from packcli.dem.experiments.tap import hausner_se

    poured = [0.50, 0.52, 0.54, 0.56]
    # every column 4 % denser tapped: the ratio is the same in each, though the PFs vary by column
    # (which, counted as two independent errors, would give the ratio one of 0.036)
    assert hausner_se(1.04, poured, [1.04 * p for p in poured], 0.0) == pytest.approx(0.0, abs=1e-12)
    # with the plateau fit's relative error alone, that is the ratio's
    assert hausner_se(1.04, poured, [1.04 * p for p in poured], 0.01) == pytest.approx(0.0104)
    # columns that compact differently: the SE of the mean of four ratios 1.02, 1.04, 1.06, 1.08
    # (SD 0.0258, over sqrt 4), relative to their mean 1.05, carried to the bed's ratio
    se = hausner_se(1.05, [0.5] * 4, [0.51, 0.52, 0.53, 0.54], 0.0)
    assert se == pytest.approx(math.sqrt(((0.03**2 + 0.01**2) * 2) / 3) / 2, rel=1e-9)
    assert math.isnan(hausner_se(1.05, [0.5], [0.51], 0.0))  # one column: no spread to take
    assert math.isnan(hausner_se(1.05, [], [], 0.0))


@pytest.mark.liggghts
def test_the_default_tap_compacts_a_mixture_rather_than_un_mixing_it(tapped):
    mix = tapped["1:1"]
    assert mix.ok, mix.message
    m = mix.result
    # compacted: the plateau 5 % or more above the poured bed (two seeds of benchmarks/tap_strength.py
    # at 0.13-0.4 coarse diameters: Hausner 1.10-1.12, a plateau of 0.64, above the one-size beds'
    # 0.62; strokes of 4 and 40 diameters leave it at 1.02-1.03)
    assert m["hausner_ratio"] > 1.05 and m["tap_pf"] > m["tap_pf_last"] - 0.005
    # not un-mixed: the top third holds at most 0.3 more coarse volume fraction than the bottom third
    # (0.18 in the benchmark; strokes of 1.3, 4 and 40 diameters take the same bed to 0.5-0.8)
    assert m["segregation"] < 0.3, m["segregation_curve"]
    assert m["bulk_segregation"] < 0.15  # the pour itself mixes
    # two sizes 1.9 apart cannot crystallise as one size can
    assert m["crystalline"] < 0.02
    from packcli.dem.sweep import order_summary

    assert order_summary([mix]) is None


@pytest.mark.liggghts
def test_a_real_tapped_bed_never_has_more_energy_than_it_was_given(tapped):
    """Conservation, on the two real tapped beds: at no chunk of the pour or of 40-100 taps is the
    translational kinetic energy more than the powder's potential energy as inserted plus the
    taps' ½ M v² (packcli.dem.energy_budget; over 2,180 recorded runs of the paper case it peaked
    at 21 % of it, in the pour); and the bound is not vacuous: the pour reaches a tenth of it."""
    import json
    from pathlib import Path

    from packcli.dem.energy_budget import energy_budget_of_meta
    from packcli.dem.runner import chunk_energies

    for st in tapped.values():
        folder = Path(st.folder)
        budget = energy_budget_of_meta(json.loads((folder / "meta.json").read_text()))
        chunks = [(stage, ke) for stage, _, ke in chunk_energies((folder / "stdout.txt").read_text())]
        assert {stage for stage, _ in chunks} >= {"fill", "tap1", f"tap{st.result['taps']}"}
        assert max(ke / budget.limit(stage) for stage, ke in chunks) < 1.0
        assert 0.1 < max(ke for stage, ke in chunks if stage == "fill") / budget.limit("fill")
        # each tap's first chunk holds less than the tap's ½ M v² (what a tap's compaction releases
        # in one chunk is far less; measured: at most 8 % of it is left after the chunk)
        firsts = {}
        for stage, ke in chunks:
            firsts.setdefault(stage, ke)
        assert all(ke < budget.per_tap_j for stage, ke in firsts.items() if stage != "fill")


@pytest.mark.liggghts
def test_a_tap_left_moving_between_dumped_taps_keeps_the_runs_numbers_a_dumped_one_does_not(tapped, dem_runs,
                                                                                             tmp_path, runner):
    """The paper case's adhesive 4:4 bed had one tap of 60 (not dumped) still moving at its cap, and
    lost every number with it. The mixture's real run, recorded as if one of its taps had not come
    to rest, under the analysis before the rule: the next sweep reads it again from its dumps
    (LIGGGHTS does not run), and whether it gives numbers depends on whether that tap was measured."""
    import json
    import shutil

    from packcli.dem.experiments import read_results
    from packcli.dem.runner import execute, load_status

    r, st = dem_runs("tap", "1:1", **MIXED)
    assert st.ok, st.message
    dumped = json.loads(r.files["meta.json"])["protocol"]["dump_taps"]
    done = st.result["taps"]
    between = next(f"tap{t}" for t in range(1, done + 1) if t not in dumped)
    last_dumped = f"tap{max(t for t in dumped if t <= done)}"

    def recorded_unsettled(stage, sweep=True):
        base = tmp_path / (stage + ("" if sweep else "-analysed"))
        shutil.copytree(st.folder, base / r.run_id)
        old = load_status(base / r.run_id)
        old.status, old.message, old.analysis_version = "not_settled", f"did not settle within the time cap: {stage}", 5
        old.stages_settled.remove(stage)
        old.stages_not_settled = [stage]
        (base / r.run_id / "status.json").write_text(old.to_json())
        (base / r.run_id / "result.json").unlink()
        if not sweep:
            return base / r.run_id
        return execute(r, base, timeout_s=600, read_results=read_results), base / r.run_id

    again, folder = recorded_unsettled(between)
    assert again.ok and again.cached and between in again.message, again.message
    assert again.result["tap_pf"] == st.result["tap_pf"] and again.result["bulk_pf"] == st.result["bulk_pf"]
    kept = load_status(folder)
    assert kept.status == "finished" and kept.stages_not_settled == [between]
    assert kept.analysis_version == read_results.version and (folder / "result.json").exists()

    measured, folder = recorded_unsettled(last_dumped)
    assert measured.status == "not_settled" and not measured.ok and last_dumped in measured.message
    assert not (folder / "result.json").exists()
    # packcli analyse applies the same rule to the folder as recorded
    from packcli.cli import main

    res = runner.invoke(main, ["analyse", str(recorded_unsettled(between, sweep=False))])
    assert res.exit_code == 0 and f"tap_pf: {st.result['tap_pf']:.4g}" in res.output, res.output
    res = runner.invoke(main, ["analyse", str(recorded_unsettled(last_dumped, sweep=False))])
    assert res.exit_code == 1 and "the run ended as not_settled" in res.stderr, res.output


@pytest.mark.liggghts
def test_a_sweep_names_the_runs_whose_numbers_stand_past_a_tap_left_moving(tmp_path, runner, liggghts):
    """A run that keeps its numbers with a tap between dumps still moving at its cap (the rule
    above) says so in the sweep's summary and its --json, not only in its status.json: the
    paper case's adhesive beds had such taps in three of nine runs, which the summary hid."""
    import json

    from conftest import dem_case_copy

    from packcli.cli import main
    from packcli.dem.runner import load_status

    case = dem_case_copy(tmp_path / "case", {"taps = 3\n": "taps = 12\n"})  # dumps 1-10 and 12
    args = ["sweep", str(case), "--experiments", "tap", "--mixtures", "1:1", "--replicates", "1", "--jobs", "1",
            "--resolution", "quick"]
    res = runner.invoke(main, args)
    assert res.exit_code == 0 and " note " not in res.output, res.output
    folder, = (case / "results" / "dem" / "baseline" / "quick" / "runs").glob("tap-1-1-*")
    assert 11 not in json.loads((folder / "meta.json").read_text())["protocol"]["dump_taps"]
    st = load_status(folder)
    assert st.ok and "tap11" in st.stages_settled, st.stages_settled
    # recorded as if tap 11 had run to its cap, under the analysis before the rule
    st.status, st.message, st.analysis_version = "not_settled", "did not settle within the time cap: tap11", 5
    st.stages_settled.remove("tap11")
    st.stages_not_settled = ["tap11"]
    (folder / "status.json").write_text(st.to_json())
    (folder / "result.json").unlink()
    res = runner.invoke(main, args)
    assert res.exit_code == 0, res.output
    line = next(l for l in res.output.splitlines() if l.startswith("  note "))
    assert folder.name in line and "tap11 did not come to rest within its cap" in line, res.output
    assert "tap_pf" in res.output  # its numbers stand beside the note
    res = runner.invoke(main, [*args, "--json"])
    assert res.exit_code == 0, res.output
    noted, = json.loads(res.output)["stages_not_settled"]
    assert noted["run_id"] == folder.name and noted["stages"] == ["tap11"]
